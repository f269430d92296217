"""Built-in tasks (entry points of the ``locomimic.tasks`` group): each subpackage registers its tasks when imported."""
