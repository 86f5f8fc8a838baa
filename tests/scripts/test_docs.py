"""The documented examples run as written and print what the docs say (scripts/dev/check_docs.py).

The ``quick`` and ``synopsis`` examples of README.md and docs/*.md run here, each document's
in order in one directory (an example may use the files an earlier one wrote); the ``long``
ones run in ``python scripts/dev/check_docs.py`` before a release.
"""

from pathlib import Path

import pytest

from scripts.dev import check_docs

ROOT = Path(__file__).resolve().parents[2]

EXAMPLES, GENERATED = check_docs.collect()
TESTED = ("quick", "synopsis")
DOCUMENTS = sorted({e.path for e in EXAMPLES if e.kind in TESTED})


def test_the_docs_have_tested_examples():
    counts = {kind: sum(e.kind == kind for e in EXAMPLES) for kind in check_docs.KINDS}
    assert counts["quick"] >= 6 and counts["synopsis"] >= 8 and counts["long"] >= 3
    assert sum(e.expected is not None for e in EXAMPLES if e.kind == "quick") >= 5


@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: p.name)
def test_documented_examples_run_as_written(path, tmp_path):
    for name in (".venv", "scripts"):
        (tmp_path / name).symlink_to(ROOT / name)
    failed = []
    for example in (e for e in EXAMPLES if e.path == path):
        if example.kind in (*TESTED, "file"):
            ok, text = check_docs.run_example(example, tmp_path, timeout=300)
            if not ok:
                failed.append(f"{example.where}: {text}")
    assert not failed, "\n".join(failed)


def test_the_comparison_and_the_synopsis_check_can_fail():
    assert check_docs.matches("a ... s\n...\nend", "a 3.2 s\nx\ny\nend\n")
    assert not check_docs.matches("payoff 3.976", "payoff 3.977")
    assert not check_docs.matches("a\nb", "a\n")
    problems = check_docs.synopsis_problems(".venv/bin/territory play [--seeed S] [--seed S]")
    assert problems == ["--seeed: no such option of territory play"]
    assert check_docs.synopsis_problems(
        "scripts/measure/learning_guards.py [--quick] [--fast]"
    ) == ["--fast: no such option of scripts/measure/learning_guards.py"]


def test_generated_tables_differ_only_in_their_timings():
    old = "substeps  payoff  us\n       1  4.0813  ~228\n"
    assert check_docs.same_table(old, "substeps  payoff    us\n       1  4.0813  ~1285\n")
    assert not check_docs.same_table(old, "substeps  payoff  us\n       1  4.0814  ~228\n")
    assert not check_docs.same_table(old, "substeps  payoff  us\n       1  4.0813  228\n")
    assert not check_docs.same_table(old, old + "       2  4.1195  ~325\n")


def test_a_marker_without_a_fenced_block_is_refused(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("<!-- example: quick -->\ntext, no block\n")
    with pytest.raises(ValueError, match="fenced block"):
        check_docs.parse(page)


# The tables printed from files alone (no games): a study's plan, a committed run's summary.
FROM_FILES = [
    b for b in GENERATED if "--plan" in b.command or "train_sb3.py --markdown" in b.command
]


@pytest.mark.parametrize("block", FROM_FILES, ids=lambda b: b.command)
def test_the_generated_tables_from_files_are_current(block):
    assert check_docs.run_generated(block, timeout=120) == block.text
