"""``locomimic-tasks``: list the registered tasks and agents (built-in and from installed packages)."""

from __future__ import annotations


def main() -> None:
    from locomimic.registry import get_agent, get_task, list_agents, list_tasks

    names = list_tasks()
    width = max(map(len, names), default=0) + 2
    for name in names:
        spec = get_task(name)
        tuned = ", ".join(sorted(set(spec.agents) | set(spec.agent_env))) or "-"
        print(f"{name:<{width}} tuned for: {tuned:<28} {spec.description}")
    agents = list_agents()
    print(f"Every task trains with agent={' | '.join(agents)}; 'tuned for' lists the agents the task sets defaults for.")
    width = max(map(len, agents), default=0) + 2
    for name in agents:
        print(f"  {name:<{width}} {get_agent(name).description}")


if __name__ == "__main__":
    main()
