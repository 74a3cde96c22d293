"""Write ``tests/data/pinned_summaries.json``: the summaries the refactors must keep.

Run once before a change that must not alter results; ``tests/test_pinned.py`` then flies
the same runs and compares. Each entry is one landing (seed 7) of a built-in controller in
one wind (:data:`PINS`), its ``summary.json`` without the fields that vary between
machines (step times, version, the scenario echo), plus the sums of a few logged columns
(a cheap fingerprint of the whole time series).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import carrier_landing as cl

WINDS = ("calm", "light", "moderate", "severe")
# The CAPFs in every wind; the gradient baselines (seconds a landing) in severe wind only.
PINS = tuple((c, w) for c in ("capf-improved", "capf") for w in WINDS) + (
    ("nmpc-ipopt", "severe"),
    ("nmpc-rti", "severe"),
)
SEED = 7
FINGERPRINT_COLUMNS = ("h_m", "u_mps", "delta_e_rad", "delta_t", "deck_pred_now_m")
VOLATILE = ("config", "version", "step_time_ms")
PINNED = Path(__file__).resolve().parents[1] / "tests" / "data" / "pinned_summaries.json"


def pinned_entry(controller: str, wind: str) -> dict:
    """One landing's comparable summary and column fingerprint."""
    scenario = cl.with_overrides(cl.load_scenario(None), {"environment.wind.scale": wind})
    result = cl.simulate(scenario, controller=controller, seed=SEED)
    summary = {k: v for k, v in result.summary.items() if k not in VOLATILE}
    summary["fingerprint"] = {c: float(result.data[c].sum()) for c in FINGERPRINT_COLUMNS}
    return summary


def main() -> None:
    entries = {f"{c}/{w}": pinned_entry(c, w) for c, w in PINS}
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else PINNED
    target.write_text(json.dumps(entries, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(entries)} pinned summaries to {target}")


if __name__ == "__main__":
    main()
