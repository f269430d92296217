"""Built-in tasks. Each subpackage registers its tasks when imported."""


def register_builtin_tasks() -> None:
    """Entry point of the ``locomimic.tasks`` group: import the built-in task packages."""
    import importlib

    for name in ("cartpole", "tracking", "passive_walker"):
        importlib.import_module(f"locomimic.tasks.{name}")
