"""``scripts/measure/team_radius.py``: the radius-aware team table, as the docs hold it."""

from scripts.dev import check_docs
from scripts.measure import team_radius


def test_the_table_plays_the_games_and_the_docs_hold_it(capsys):
    from sim.team.game import CompiledTeamGames
    from sim.team.rules import TeamConfig

    script = team_radius
    rows = script.run()
    assert list(rows) == ["2v1", "1v2", "2v2", "3v2", "2v3", "3v3"]
    games = CompiledTeamGames()
    for shape, row in rows.items():
        assert len(set(row.values())) == 4  # every pairing plays a game of its own
        rec = games.play(TeamConfig(shape), "ne-r", "optimal-r")
        assert row["ne-r", "optimal-r"] == (rec.team_payoff, rec.reached, rec.n_invaders)
    table = script.markdown(rows)
    _, generated = check_docs.collect()
    blocks = [
        b for b in generated if b.command == "python scripts/measure/team_radius.py --markdown"
    ]
    assert {b.path.name for b in blocks} == {"usage.md", "results.md"}
    assert all(b.text == table for b in blocks)
    script.main([])
    out = capsys.readouterr().out
    assert "not proven equilibria" in out and "x baseline" in out
