"""Rewrite ``tests/golden/missions.npz``, the missions ``tests/test_golden_missions.py``
locks, from the code as it is now, and print what changed against the old file.

Run it only after a change that is meant to change mission behaviour (or after editing
the cases in ``tests/golden_missions.py``), then review and commit the new file with the
change: ``python scripts/update_golden.py``.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from golden_missions import CASES, GOLDEN, differences, load_golden, record, run_case, save_golden


def main() -> int:
    old = load_golden(GOLDEN)[1] if GOLDEN.exists() else {}
    recordings = {}
    for name in CASES:
        recordings[name] = record(run_case(name))
        changed = differences(recordings[name], old[name]) if name in old else ["new case"]
        print(f"{name}: " + ("unchanged" if not changed else "\n  " + "\n  ".join(changed)))
    for name in sorted(old.keys() - CASES.keys()):
        print(f"{name}: removed")
    save_golden(recordings, GOLDEN)
    print(f"wrote {GOLDEN} ({GOLDEN.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
