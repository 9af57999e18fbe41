"""The project's ``ros2`` command: the ros2cli verbs the project uses (see ``main``)."""
