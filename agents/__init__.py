"""Built-in agents: PPO (rsl-rl), SAC and MeanSAC, TD-MPC2. Each subpackage registers its agents when imported."""


def register_builtin_agents() -> None:
    """Entry point of the ``locomimic.agents`` group: import the built-in agent packages."""
    import importlib
    import warnings

    for name in ("ppo", "sac", "tdmpc2"):
        try:
            importlib.import_module(f"locomimic.agents.{name}")
        except Exception as e:  # one broken agent package must not hide the others
            warnings.warn(f"locomimic: built-in agent package {name!r} failed to import: {e}", stacklevel=2)
