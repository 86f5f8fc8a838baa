"""Shipped studies run by name; --plan prints a study's cells and runs nothing."""

from pathlib import Path

from learning.experiments.study.spec import load_study, shipped_studies, study_path


def test_the_shipped_studies_load_by_name_and_ship_with_the_package():
    names = shipped_studies()
    shipped = ["drive", "finetune", "finetune_improved", "noise", "traction", "traction_engines"]
    assert sorted(names) == shipped
    for name, path in names.items():
        assert study_path(name) == path
        assert load_study(name).cells  # every one checks and expands


def test_plan_counts_each_sweeps_cells_as_a_run_would(run_cli, tmp_path):
    code, out, _ = run_cli(["study", "traction", "--plan"])
    assert code == 0
    lines = out.splitlines()
    assert lines[0] == "study traction (traction.toml): 48 cells"
    counted = sum(int(line.rsplit("= ", 1)[1].split()[0]) for line in lines[1:])
    assert counted == len(load_study("traction").cells) == 48
    assert not list(Path.cwd().glob("runs/study-traction"))  # nothing ran, nothing written


def test_a_file_path_still_runs_and_an_unknown_name_lists_the_shipped_ones(run_cli, tmp_path):
    code, out, _ = run_cli(["study", str(study_path("noise")), "--plan"])
    assert code == 0 and out.startswith("study noise (noise.toml): 72 cells")
    code, _, err = run_cli(["study", "tracton", "--plan"])
    shipped = "drive, finetune, finetune_improved, noise, traction, traction_engines"
    assert code == 2 and shipped in err
    assert "tracton" in err and len(err.strip().splitlines()) == 1


def test_several_studies_only_with_plan_and_markdown_only_with_plan(run_cli):
    code, _, err = run_cli(["study", "drive", "noise"])
    assert code == 2 and "one study at a time" in err
    code, _, err = run_cli(["study", "drive", "--markdown"])
    assert code == 2 and "--markdown: only with --plan" in err
    code, out, _ = run_cli(["study", "drive", "noise", "--plan", "--markdown"])
    assert code == 0 and out.count("\n| `") == 2
