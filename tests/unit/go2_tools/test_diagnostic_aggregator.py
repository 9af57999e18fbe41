"""The diagnostic_aggregator stand-in's bookkeeping: newest status per name, STALE after the timeout."""

import pytest

from go2_tools.diagnostic_aggregator import ERROR, OK, STALE, WARN, Aggregator, AggregatorConfig


def test_newest_status_per_name_under_the_path_with_a_worst_level_summary():
    agg = Aggregator(AggregatorConfig(stale_after_s=5.0, path="go2"))
    agg.update("ccmpc", OK, "ok", [("solved", 10)], now=0.0)
    agg.update("state_estimator", WARN, "late_mpc grew", [("ticks", 100)], now=0.5)
    agg.update("ccmpc", OK, "ok", [("solved", 20)], now=1.0)
    summary, ccmpc, llc = agg.report(now=2.0)
    assert (summary.name, summary.level, summary.message) == ("/go2", WARN, "state_estimator WARN")
    assert (ccmpc.name, ccmpc.level, ccmpc.values) == ("/go2/ccmpc", OK, [("solved", "20")])
    assert (llc.name, llc.level) == ("/go2/state_estimator", WARN)


def test_a_status_not_updated_within_the_timeout_is_stale_and_keeps_what_it_said():
    agg = Aggregator(AggregatorConfig(stale_after_s=2.0))
    agg.update("policy", OK, "ok", [("published", 50)], now=10.0)
    agg.update("ccmpc", ERROR, "qp failed", [], now=11.5)
    assert [i.level for i in agg.report(now=12.0)] == [ERROR, ERROR, OK]  # 2.0 s: not yet
    summary, ccmpc, policy = agg.report(now=12.5)  # policy 2.5 s old, ccmpc 1.0 s
    assert policy.level == STALE and policy.values == [("published", "50")]
    assert policy.message == "no update for 2.5 s (last: OK, ok)"
    assert ccmpc.level == ERROR and summary.level == STALE


def test_nothing_received_is_a_stale_summary_and_unknown_levels_count_as_errors():
    agg = Aggregator()
    (summary,) = agg.report(now=0.0)
    assert summary.level == STALE and summary.message == "no diagnostics received"
    agg.update("x", 7, "odd", [], now=0.0)
    assert agg.report(now=0.0)[1].level == ERROR and "unknown level 7" in agg.report(now=0.0)[1].message


@pytest.mark.parametrize("kwargs", [{"stale_after_s": 0.0}, {"publish_period_s": -1.0}, {"path": " "}, {"path": "/"}])
def test_bad_settings_are_refused(kwargs):
    with pytest.raises(ValueError):
        AggregatorConfig(**kwargs)
