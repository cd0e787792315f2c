"""Registration of the handling environments with Gymnasium (run by ``import mhandling``).

Gymnasium 1.x loads no plugins by entry point: ``import mhandling`` registers the ids below,
after which ``gymnasium.make("mhandling/TwoArmsTwoMobiles-v0")`` works. For
``gymnasium.make("mhandling:TwoArmsTwoMobiles-v0")`` (which imports ``mhandling`` itself and
then looks the name up without its namespace) each id is also registered without the
``mhandling/`` prefix. Registering imports neither the environments nor MuJoCo.
"""

from __future__ import annotations

#: Environment name -> bundled scenario.
BUNDLED_ENVS: dict[str, str] = {
    "DualArmTable": "dual_arm_table",
    "TwoArmsOneMobile": "two_arms_one_mobile",
    "TwoArmsTwoMobiles": "two_arms_two_mobiles",
    "Assembly": "assembly",
    "SimpleFactory": "simple_factory",
    "AssemblyChain": "assembly_chain",
}
NAMESPACE = "mhandling"
VERSION = "v0"


def env_ids() -> list[str]:
    """Every registered id, namespaced: ``mhandling/<Name>-v0``."""
    return [f"{NAMESPACE}/{name}-{VERSION}" for name in [*BUNDLED_ENVS, "RandomFactory"]]


def register_envs() -> None:
    """Register every environment (again harmlessly: ids already present are kept)."""
    from gymnasium.envs.registration import register, registry

    entries: list[tuple[str, str, dict[str, object]]] = [
        (name, "mhandling.envs.handling:HandlingEnv", {"scenario": scenario})
        for name, scenario in BUNDLED_ENVS.items()
    ]
    entries.append(("RandomFactory", "mhandling.envs.handling:RandomFactoryEnv", {}))
    for name, entry_point, kwargs in entries:
        for env_id in (f"{NAMESPACE}/{name}-{VERSION}", f"{name}-{VERSION}"):
            if env_id not in registry:
                register(id=env_id, entry_point=entry_point, kwargs=dict(kwargs))
