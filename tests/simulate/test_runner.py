"""The pool runner: a failing episode is reported and the others are still written."""

from __future__ import annotations

import csv
from pathlib import Path

from backend.simulate import experiments as ex
from backend.simulate.runner import done_keys, run_episodes


def test_a_failing_episode_is_reported_and_the_rest_written(tmp_path: Path) -> None:
    user = ex.POPULATIONS["expertise"][0]
    good = [ex.EpisodeSpec(agent, "SMALL1", 0, "expertise", user, 10, 20, "belief")
            for agent in ("no_assist", "heuristic_interrupt")]
    bad = ex.EpisodeSpec("no_assist", "NO_SUCH_MAP", 0, "expertise", user, 10, 20, "belief")
    out = tmp_path / "r.csv"
    result = run_episodes([good[0], bad, good[1]], out, workers=2, progress=False)
    assert result.completed == 2 and not result.ok
    assert [key for key, _ in result.failed] == [bad.key()]
    assert "KeyError" in result.failed[0][1]
    with out.open(newline="") as fh:
        assert len(list(csv.DictReader(fh))) == 2
    assert done_keys(out) == {s.key() for s in good}
    assert done_keys(tmp_path / "missing.csv") == set()
