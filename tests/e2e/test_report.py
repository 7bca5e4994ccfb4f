import pytest

from tests.helpers import flags, invoke


@pytest.mark.slow
# Alone it takes 240-260 s on this repository's 2-core machine; beside the distributed tests of
# the other worker it once took more than 600.
@pytest.mark.timeout(900)
def test_report_rebuilds_tables_and_plots_from_nothing(tmp_path):
    out = tmp_path / "report"
    result = invoke("report", *flags(out=out, seeds=10, max_words=3, workers=1))
    assert result.exit_code == 0
    text = (out / "report.md").read_text()
    for heading in (
        "## Side by side",
        "## Language size",
        "## Changed task",
        "## Sensitivity to z",
        "## Compositional utterances",
        "## Populations",
    ):
        assert heading in text
    for plot in (
        "convergence_histograms.png",
        "convergence_vs_language_size.png",
        "relearning_vs_learning.png",
        "sensitivity_to_z.png",
        "compositional_vs_holistic.png",
        "population.png",
    ):
        assert (out / plot).stat().st_size > 10_000
        assert f"]({plot})" in text
