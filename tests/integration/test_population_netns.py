"""A population over two hosts (network namespaces joined through a router's hub), an arena
on each, robots migrating between them, plainly and securely (mutual TLS, each arena and
robot an identity in the access control): the in-process population's records."""

import pytest

from deploy.rigs.netns import NamespacesUnavailable, hub_and_leaves
from deploy.rigs.population_netns import start_population_over
from deploy.rigs.population_secure import init_population_credentials
from schemas.population import PopulationSettings
from world.engines.population import arena_rounds, play_population, replayed

pytestmark = pytest.mark.integration


@pytest.mark.timeout(300)
@pytest.mark.parametrize("secure", [False, True], ids=["plain", "secure"])
def test_a_population_over_two_hosts_equals_the_in_process_one(tmp_path, secure):
    settings = PopulationSettings(robots=8, arenas=2, migration=0.2, rounds=40, seed=9)
    credentials = None
    if secure:
        credentials = tmp_path / "credentials"
        init_population_credentials(
            credentials, robots=8, arenas=2, router_hosts=("10.77.1.1", "10.77.2.1")
        )
    try:
        with hub_and_leaves("east", "west") as network:
            started = start_population_over(
                network,
                settings,
                tmp_path / "runs",
                {"east": [0], "west": [1]},
                secure=credentials,
            )
            codes = started.wait_for_arenas(timeout_secs=200)
    except NamespacesUnavailable as reason:
        pytest.skip(f"{reason} (CI runs the suite as root)")
    assert {name: code for name, code in codes.items() if name != "router"} == {
        name: 0 for name in codes if name != "router"
    }
    rounds = arena_rounds(started.run_dir, settings)
    played = replayed(settings, rounds)
    expected = play_population(settings)
    assert [r.as_json() for r in played.records] == [r.as_json() for r in expected.records]
    assert played.stages == expected.stages  # each host's arena moved its bodies alike
    migrations = [move for record in played.records for move in record.migrations]
    assert {(here, to) for _, here, to in migrations} == {(0, 1), (1, 0)}
