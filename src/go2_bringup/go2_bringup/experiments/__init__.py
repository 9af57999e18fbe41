"""The paper's experiments: protocols, trial runner, bag analysis, tables/plots, REPORT.md."""
