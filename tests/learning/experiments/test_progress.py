"""Stage progress: shares of the whole, the time left, silence off a terminal."""

import io

import pytest

from learning.experiments.infra.progress import Stages


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_share_done_counts_finished_stages_and_the_running_ones_part():
    stages = Stages({"train": 1.0, "evaluate": 3.0}, stream=io.StringIO())
    assert stages.done == 0.0 and stages.left() is None
    stages.start("train")
    stages.advance_by(1, 2)
    assert stages.done == pytest.approx(0.125)
    stages.start("evaluate")  # finishes "train"
    assert stages.done == pytest.approx(0.25)
    stages.advance(0.5)
    assert stages.done == pytest.approx(0.625)
    assert stages.left() is not None and stages.left() >= 0.0
    stages.finish()
    assert stages.done == pytest.approx(1.0) and stages.left() == pytest.approx(0.0)


def test_one_line_per_stage_on_a_terminal_with_its_share_and_the_time_left():
    out = Terminal()
    with Stages({"train": 1.0, "evaluate": 3.0}, stream=out) as stages:
        stages.start("train")
        stages.advance(1.0)
        stages.write("a line of the command's own")
        stages.start("evaluate")
    text = out.getvalue()
    assert "[1/2] train (25 % of the whole)" in text
    assert "[2/2] evaluate (75 % of the whole)" in text
    assert "left" in text and "a line of the command's own" in text


def test_silent_off_a_terminal_but_for_the_commands_own_lines():
    out = io.StringIO()
    with Stages({"train": 1.0}, stream=out) as stages:
        stages.start("train")
        stages.advance(0.5)
        stages.write("own line")
    assert out.getvalue() == "own line\n"


def test_an_unknown_stage_or_no_share_is_refused():
    with pytest.raises(ValueError, match="shares"):
        Stages({"train": 0.0})
    with pytest.raises(ValueError, match="stage: one of train"):
        Stages({"train": 1.0}, stream=io.StringIO()).start("report")
