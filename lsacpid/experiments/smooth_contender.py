"""The robustness study's smooth-gains contender: of make paper's smooth-gains sweeps (CAPS,
residual gains around the fixed PID, both, the learned temperature: issue 26), the one the
robustness step tests beside plain LSAC, SAC and the fixed PIDs under every operating condition.

The rule, fixed before any of them is tested under a condition: the sweep whose runs have the
highest IQM final success rate over seeds (the last 100 training episodes: the smooth-gains
table's score), then the lowest IQM final mean |e_m|, then the sweep named first. It reads only
the training scores the report's smooth-gains table shows, never a robustness test.

    python -m lsacpid.experiments.smooth_contender runs/paper/caps runs/paper/residual \\
        runs/paper/residual_caps runs/paper/auto_alpha --out runs/paper/smooth_contender.txt

writes the chosen sweep's finished trial folders to ``--out``, one per line (make paper passes
them to ``make robustness``), and prints the choice with every sweep's two IQMs.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from lsacpid.errors import LsacpidError
from lsacpid.storage.fileio import atomic_write_text

#: The rule's scores, in order: (score key, higher is better).
RULE = (("final_success_rate", True), ("final_abs_em", False))


def rank(sweeps: Sequence[Path]) -> list[tuple[Path, list[Path], tuple[float, ...]]]:
    """Each sweep folder's finished runs and its IQMs of the ``RULE`` scores, best first by the
    rule (a sweep without a finished trial is an error)."""
    from lsacpid.experiments.report import estimate, read_inputs

    ranked = []
    for sweep in sweeps:
        found = read_inputs([sweep])
        if not found.sweeps:
            raise LsacpidError(f"{sweep}: not a sweep folder")
        [(_, groups)] = found.sweeps
        if len(groups) != 1:
            raise LsacpidError(f"{sweep}: {len(groups)} swept settings; a smooth-gains sweep has one")
        iqms = tuple(estimate(groups[0], key).iqm for key, _ in RULE)
        if any(math.isnan(v) for v in iqms):
            raise LsacpidError(f"{sweep}: its runs have no final success rate or |e_m|")
        ranked.append((sweep, groups[0].runs, iqms))
    # a stable sort: a tie keeps the order the sweeps were named in
    return sorted(ranked, key=lambda r: tuple(-v if high else v for v, (_, high) in zip(r[2], RULE)))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweeps", nargs="+", type=Path, help="the smooth-gains sweep folders")
    parser.add_argument("--out", type=Path, required=True, help="file for the chosen sweep's trial folders")
    a = parser.parse_args(argv)
    try:
        if a.out.is_dir() or not a.out.parent.is_dir():
            raise LsacpidError(f"--out: expected a file name in an existing folder, got {a.out}")
        ranked = rank(a.sweeps)
    except LsacpidError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    best, runs, _ = ranked[0]
    atomic_write_text(a.out, "".join(f"{r}\n" for r in runs))
    scores = "; ".join(f"{s.name} {v[0]:.3g} / {v[1]:.3g} ({len(r)} seeds)" for s, r, v in ranked)
    print(f"smooth-gains contender for robustness: {best.name} (IQM final success / mean |e_m|: {scores}) -> {a.out}",
          flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
