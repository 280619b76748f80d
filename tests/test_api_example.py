"""docs/api.md's runnable example (examples/script_walk.py) runs and does what it says."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_script_walk_example_builds_ticks_reads_and_plugs_in_a_gesture():
    r = subprocess.run([sys.executable, "examples/script_walk.py"], cwd=ROOT, capture_output=True, text=True,
                       timeout=180, check=False)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    events = re.findall(r"t=\s*([\d.]+) s  event (\w+) (\w+)", out)
    names = [(name, kind) for _, name, kind in events]
    assert names.index(("walk_in_place", "start")) < names.index(("hand_raise", "raise"))
    assert names.index(("hand_raise", "raise")) < names.index(("hand_raise", "lower"))
    assert names.index(("hand_raise", "lower")) < names.index(("walk_in_place", "stop"))
    times = {(name, kind): float(t) for t, name, kind in events}
    assert 3.0 <= times[("hand_raise", "raise")] < 4.5             # the wave starts at 3 s, lasts 2 s
    assert 5.0 <= times[("hand_raise", "lower")] < 6.5
    walked = float(re.search(r"from parts: walked ([\d.]+) m", out).group(1))
    assert walked > 3.0
    assert "components: Skeleton, Character" in out
    assert re.search(r"t= 4\.0 s  walking", out)
    assert re.search(r"from a scenario: walk_into_wall for 4\.0 s: path [\d.]+ m, collisions 0", out)


def test_the_example_is_the_one_docs_api_md_shows():
    doc = (ROOT / "docs" / "api.md").read_text()
    assert "examples/script_walk.py" in doc
    assert "class HandRaise(GestureSystem)" in doc
    # the gesture is the installable example package's, which the script imports
    assert "class HandRaise(GestureSystem)" in (ROOT / "examples" / "hand_raise" / "wipnav_hand_raise" /
                                               "__init__.py").read_text()
    assert "from wipnav_hand_raise import HandRaise" in (ROOT / "examples" / "script_walk.py").read_text()
