"""Hydra ``agent`` group entries built from the runners' config dataclasses (one source of defaults).

PPO's entry is ``conf/agent/ppo.yaml`` (rsl-rl's dict format); SAC, MeanSAC and TD-MPC2 are
generated here from :class:`SacCfg` / :class:`TdMpc2Cfg`, so a new field appears on the command
line without a YAML copy to keep in sync.
"""

from __future__ import annotations

from hydra.core.config_store import ConfigStore

_done = False


def register_agent_configs() -> None:
    global _done
    if _done:
        return
    from locomimic.agents.sac.config import SacCfg, mean_sac_cfg
    from locomimic.agents.tdmpc2.config import TdMpc2Cfg

    cs = ConfigStore.instance()
    cs.store(group="agent", name="sac", node={"runner": "sac", **SacCfg().to_dict()})
    cs.store(group="agent", name="meansac", node={"runner": "sac", **mean_sac_cfg().to_dict()})
    cs.store(group="agent", name="tdmpc2", node={"runner": "tdmpc2", **TdMpc2Cfg().to_dict()})
    _done = True
