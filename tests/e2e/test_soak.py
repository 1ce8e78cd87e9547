"""The soak's short form (tests/bench/soak.py runs two hours by hand): two minutes of MAVSDK missions back to
back in real time. Only what does not depend on the machine's speed is asserted: every mission completes, and
neither process dies or is restarted. Deadline misses, period error and memory growth are printed, not judged
(they are wall-clock figures on a shared 2-core machine)."""

import json

import pytest

pytest.importorskip("mavsdk")

from tests.bench import soak


def test_two_minutes_of_missions_back_to_back(tmp_path, capsys):
    out = tmp_path / "soak.json"
    assert soak.main(["--minutes", "2", "--report-minutes", "10", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    v = result["verdict"]
    print(capsys.readouterr().out.splitlines()[-3:])
    assert v["missions_completed"] >= 2, result
    assert v["missions_failed"] == 0, result
    assert v["alive"], result
