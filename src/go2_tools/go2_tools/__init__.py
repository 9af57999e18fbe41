"""Developer tools of the Go2 stack: a ros2 CLI subset, bag recording/reading, bag plots.

Modules: ``interfaces`` (ament-index type lookup, message definitions), ``msg_format``
(ros2cli-style YAML/CSV), ``qos``, ``bag_recorder`` (``BagRecorder``, ``BagWriter``),
``bag_reader`` (``BagReader``, ``reindex``), ``plot_bag`` and ``ros2cli`` (the command).
Importing the package has no side effects and does not import rclpy.
"""
