"""Collect every `episodes.csv` (or a published study's `episodes.parquet`) under run directories
into one tidy table."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from micropush.progress import read_status


def collect(*roots: str | Path) -> pd.DataFrame:
    """Concatenate the episodes.csv / episodes.parquet files found under `roots`; adds a `run_dir` column."""
    frames = []
    for root in roots:
        files = sorted([*Path(root).rglob("episodes.csv"), *Path(root).rglob("episodes.parquet")])
        for f in files:
            status = read_status(f.parent)
            if status is not None and not status.get("complete", True):
                # a run in progress or interrupted (micropush.progress): its rows are not a result yet
                print(f"left out {f.parent}: incomplete ({status.get('done')} of {status.get('of')} episodes; "
                      "rerun its command with eval.resume=true to finish it)", file=sys.stderr)
                continue
            # a parquet file may carry the index it was written with: rows align by position here
            df = (pd.read_parquet(f) if f.suffix == ".parquet" else pd.read_csv(f)).reset_index(drop=True)
            frames.append(pd.concat([pd.DataFrame({"run_dir": [str(f.parent)] * len(df)}), df], axis=1))
    if not frames:
        raise SystemExit(f"no episodes.csv under {', '.join(map(str, roots))}")
    return pd.concat(frames, ignore_index=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("roots", nargs="+", help="run or sweep directories")
    p.add_argument("-o", "--out", help="write the collected table here (.csv or .parquet)")
    args = p.parse_args()
    df = collect(*args.roots)
    if args.out:
        (df.to_parquet if args.out.endswith(".parquet") else df.to_csv)(args.out, index=False)
    print(f"{len(df)} episodes from {df.run_dir.nunique()} runs")


if __name__ == "__main__":
    main()
