#!/usr/bin/env python3
"""Design studies of the KED FMU on Dask: parameter grids and Monte Carlo tolerance studies.

Usage: .venv/bin/python scripts/sweep.py STUDY.toml --output DIR [--workers N]
       [--scheduler ADDRESS] [--limit N] [--retry-failed] [--no-progress] [--no-plots]

Runs every case of the study (examples/studies/*.toml; the format is in
python/ked_sweep/study.py and the README's "Design studies") through the packaged FMU, each
started in its periodic steady state and simulated for one revolution, on a Dask LocalCluster
of N worker processes (default: one per core; 0: in this process, without Dask) or on the
existing cluster at ADDRESS, and writes DIR/results.csv, DIR/results.parquet and the plots.
Cases already in DIR are skipped (resume); --limit N runs N cases spread over the study.
"""
import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from ked_sweep.study import StudyError, load_study, run_study  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("study", help="study description (TOML)")
    ap.add_argument("--output", "-o", required=True, help="output folder")
    ap.add_argument("--workers", type=int, default=None,
                    help="LocalCluster worker processes (default: one per core; 0: no Dask)")
    ap.add_argument("--scheduler", help="address of an existing Dask scheduler")
    ap.add_argument("--limit", type=int, help="run only N cases, spread over the study")
    ap.add_argument("--retry-failed", action="store_true",
                    help="run the cases recorded as failed again")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--no-plots", action="store_true", help="tables only")
    args = ap.parse_args(argv)
    try:
        study = load_study(args.study)
        run_study(study, args.output, workers=args.workers, scheduler=args.scheduler,
                  limit=args.limit, retry_failed=args.retry_failed,
                  progress=not args.no_progress, plots=not args.no_plots)
    except StudyError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sweep: interrupted (the completed cases are in the output; rerun to resume)",
              file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
