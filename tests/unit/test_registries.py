"""Each name has one registry: the click choices, the models' literals and what the listing
commands print all agree."""

import typing

from click.testing import CliRunner

from agents.rules import RULES
from deploy.cli import main
from schemas.learner_settings import STRUCTURED_LEARNERS, LearnerName
from schemas.scenarios import SCENARIOS, ScenarioName


def test_every_learner_name_has_a_rule_or_a_structure_and_is_listed():
    names = set(typing.get_args(LearnerName))
    assert names == set(RULES) | set(STRUCTURED_LEARNERS)
    listed = {
        line.split()[0] for line in CliRunner().invoke(main, ["learners"]).output.splitlines()
    }
    assert listed == names


def test_every_scenario_name_has_a_shape_and_is_listed():
    assert set(typing.get_args(ScenarioName)) == set(SCENARIOS)
    output = CliRunner().invoke(main, ["scenarios"]).output
    assert {line.split()[0] for line in output.splitlines()} == set(SCENARIOS)
