"""The access control of a secure population: each arena a world identity of its own
(`arena-<a>`), each robot one (`r<i>`), and each may publish only its own part of the
population's key space (bus/keys.py) and read only what is meant for it. The dashboard
(`dashboard`) publishes nothing: it reads the arenas' round lines and ends."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from deploy.rigs.secure import (
    DASHBOARD_ID,
    LAUNCHER_ID,
    ROUTER_ID,
    RUN,
    _allow,
    watching_rules,
    write_credentials,
)


def population_ids(robots: int, arenas: int) -> list[str]:
    return [*(f"arena-{a}" for a in range(arenas)), *(f"r{i}" for i in range(robots))]


def population_access_control(robots: int, arenas: int) -> dict[str, Any]:
    common = watching_rules()
    watching = [rule["id"] for rule in common]
    rules, policies = (
        list(common),
        [{"id": LAUNCHER_ID, "subjects": [LAUNCHER_ID], "rules": watching}],
    )

    def grant(who: str, publishes: list[str], reads: list[str]) -> None:
        rules.extend(
            [
                _allow(f"{who}-publish", ["put", "delete"], ["ingress"], publishes),
                _allow(f"{who}-present", ["liveliness_token"], ["ingress"], [f"{RUN}/alive/{who}"]),
                _allow(f"{who}-read", ["declare_subscriber"], ["ingress"], reads),
                _allow(f"{who}-receive", ["put"], ["egress"], reads),
            ]
        )
        mine = [f"{who}-{r}" for r in ("publish", "present", "read", "receive")]
        policies.append({"id": who, "subjects": [who], "rules": [*watching, *mine]})

    for arena in range(arenas):
        own = f"{RUN}/arena/{arena}"
        grant(
            f"arena-{arena}",
            [
                f"{own}/end",
                f"{own}/log",
                f"{own}/rounds",
                f"{RUN}/member/*/turn",
                f"{RUN}/member/*/reinforcement",
                f"{RUN}/member/*/history",
            ],
            [
                f"{own}/action/*",
                f"{RUN}/member/*/recover",
                f"{RUN}/member/*/table",
                f"{RUN}/arena/*/log",
            ],
        )
    for robot in range(robots):
        own = f"{RUN}/member/{robot}"
        grant(
            f"r{robot}",
            [
                f"{RUN}/arena/*/action/{robot}",
                f"{RUN}/member/*/radio",
                f"{own}/recover",
                f"{own}/table",
            ],
            [
                f"{own}/turn",
                f"{own}/radio",
                f"{own}/reinforcement",
                f"{own}/history",
                f"{RUN}/arena/*/end",
            ],
        )
    watched = [f"{RUN}/arena/*/rounds", f"{RUN}/arena/*/end"]
    rules.extend(
        [
            # Each dashboard instance says it is present under a name of its own.
            _allow(
                "dashboard-present",
                ["liveliness_token"],
                ["ingress"],
                [f"{RUN}/alive/dashboard-$*"],
            ),
            _allow("dashboard-read", ["declare_subscriber"], ["ingress"], watched),
            _allow("dashboard-receive", ["put"], ["egress"], watched),
        ]
    )
    dashboard_rules = ["dashboard-present", "dashboard-read", "dashboard-receive"]
    policies.append(
        {"id": DASHBOARD_ID, "subjects": [DASHBOARD_ID], "rules": [*watching, *dashboard_rules]}
    )
    subjects = [
        {"id": name, "cert_common_names": [name]}
        for name in (LAUNCHER_ID, DASHBOARD_ID, *population_ids(robots, arenas))
    ]
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def init_population_credentials(
    directory: Path, *, robots: int, arenas: int, router_hosts: tuple[str, ...] = ()
) -> list[str]:
    """`talkbots secure init DIR --robots N --arenas A`: a population's credentials."""
    ids = [ROUTER_ID, LAUNCHER_ID, DASHBOARD_ID, *population_ids(robots, arenas)]
    acl = population_access_control(robots, arenas)
    write_credentials(directory, ids, acl, router_hosts, {"robots": robots, "arenas": arenas})
    return ids
