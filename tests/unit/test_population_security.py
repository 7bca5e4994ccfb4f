"""A secure population's access control: each arena and robot publishes only its own keys."""

from deploy.rigs.population_secure import population_access_control


def publishes(acl, who):
    return {
        key for rule in acl["rules"] if rule["id"] == f"{who}-publish" for key in rule["key_exprs"]
    }


def test_a_robot_publishes_its_own_actions_and_radio_and_no_arena_key():
    acl = population_access_control(robots=4, arenas=2)
    mine = publishes(acl, "r1")
    assert "talkbots/*/arena/*/action/1" in mine
    assert not any("/turn" in k or "/moves" in k or "/reinforcement" in k for k in mine)
    assert not any(k.endswith("/action/2") for k in mine)


def test_an_arena_publishes_turns_and_its_own_end_never_an_action():
    acl = population_access_control(robots=4, arenas=2)
    arena = publishes(acl, "arena-1")
    assert "talkbots/*/arena/1/end" in arena and "talkbots/*/arena/0/end" not in arena
    assert "talkbots/*/member/*/turn" in arena
    assert not any("/action/" in k or "/radio" in k for k in arena)
    assert acl["default_permission"] == "deny"
    assert {p["id"] for p in acl["policies"]} == {
        "launcher",
        "dashboard",
        "arena-0",
        "arena-1",
        "r0",
        "r1",
        "r2",
        "r3",
    }


def test_the_dashboard_publishes_nothing_and_reads_only_the_round_lines_and_ends():
    acl = population_access_control(robots=4, arenas=2)
    (policy,) = [p for p in acl["policies"] if p["id"] == "dashboard"]
    granted = [r for r in acl["rules"] if r["id"] in policy["rules"]]
    assert not any("put" in r["messages"] and "ingress" in r["flows"] for r in granted)
    reads = {k for r in granted if r["id"] == "dashboard-read" for k in r["key_exprs"]}
    assert reads == {"talkbots/*/arena/*/rounds", "talkbots/*/arena/*/end"}
