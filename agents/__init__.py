"""Built-in agents (entry points of the ``locomimic.agents`` group): PPO (rsl-rl), SAC and MeanSAC, TD-MPC2;
each subpackage registers its agents when imported."""
