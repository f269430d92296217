"""``locomimic-tasks``: list the registered tasks (built-in and from installed packages)."""

from __future__ import annotations


def main() -> None:
    from locomimic.registry import get_task, list_tasks

    names = list_tasks()
    width = max(map(len, names), default=0) + 2
    for name in names:
        spec = get_task(name)
        tuned = ", ".join(sorted(set(spec.agents) | set(spec.agent_env))) or "-"
        print(f"{name:<{width}} tuned for: {tuned:<28} {spec.description}")
    print("Every task trains with agent=ppo | sac | meansac | tdmpc2; 'tuned for' lists the agents the task "
          "sets defaults for.")


if __name__ == "__main__":
    main()
