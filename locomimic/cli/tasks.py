"""``locomimic-tasks``: list the registered tasks (built-in and from installed packages)."""

from __future__ import annotations


def main() -> None:
    from locomimic.registry import get_task, list_tasks

    for name in list_tasks():
        spec = get_task(name)
        agents = ", ".join(sorted(spec.agents)) or "-"
        print(f"{name:<32} agents: {agents:<24} {spec.description}")


if __name__ == "__main__":
    main()
