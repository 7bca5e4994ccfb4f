"""Radio faults injected into real robot processes: same air as in-process, every packet counted."""

import json

import pytest

from schemas.settings import GameSettings
from tests.helpers import run_troupe
from world.engines.scalar import play

pytestmark = pytest.mark.integration

CASES = {
    "drop-0": ["--radio-drop", "0"],
    "drop-20": ["--radio-drop", "0.2"],
    "drop-100": ["--radio-drop", "1.0"],
    "bursts": ["--radio-burst", "0.1,0.3"],
    "duplicates-and-reordering": ["--radio-duplicate", "0.3", "--radio-reorder", "0.5"],
    "corruption-and-late": ["--radio-corrupt", "0.1", "--radio-late", "0.05"],
    "vocabulary-40": ["--words", "40", "--cues", "2", "--actions", "2", "--radio-drop", "0.1"],
    "vocabulary-300": ["--words", "300", "--cues", "2", "--actions", "2"],
}


def run(tmp_path, *args):
    troupe = run_troupe(tmp_path, "--robots", "3", "--seed", "4", "--iterations", "60", *args)
    return troupe.document, troupe.summary


@pytest.mark.timeout(180)
@pytest.mark.parametrize("case", sorted(CASES))
def test_faulty_air_in_processes_equals_in_process_and_balances(tmp_path, case):
    document, summary = run(tmp_path, *CASES[case])
    settings = GameSettings.model_validate_json(json.dumps(document["settings"]))
    if case != "drop-0" and not case.startswith("vocabulary-300"):
        assert not settings.radio.default.faultless
    expected = play(settings)
    assert document["records"] == [r.as_json() for r in expected.records]
    links = summary["radio"]["links"]
    assert [(link["sender"], link["receiver"]) for link in links] == [
        ("leader", "f1"),
        ("leader", "f2"),
    ]
    for link, troupe_link in zip(links, expected.troupe.links, strict=True):
        assert link["final"] is True
        assert link["packets_sent"] == link["packets_delivered"] + link["packets_dropped"]
        assert link["words_sent"] == 60
        assert (
            link["words_sent"] == link["words_heard"] + link["words_lost"] + link["words_garbled"]
        )
        counted = {k: v for k, v in link.items() if k in troupe_link.stats.as_dict()}
        assert counted == troupe_link.stats.as_dict()
    if case == "drop-100":
        assert all(link["words_heard"] == 0 for link in links)
        assert all(h is None for r in document["records"] for h in r["heard"])
        for rows in summary["lexicon"]["followers"].values():
            assert rows[-1]["word"] == "(silence)"
    if case.startswith("vocabulary") or case == "drop-0":
        assert all(link["words_heard"] == 60 - link["words_lost"] for link in links)
    if case == "vocabulary-300":
        assert all(r["heard"] == [r["word"]] * 2 for r in document["records"])
