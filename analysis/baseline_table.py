"""The baseline table: success, time and CTE over successes, progress, command variation,
fallbacks, per flow x controller x curve, from the episodes.csv files under the given directories.

    python -m analysis.baseline_table runs/multirun/<sweep-dir> [more dirs]
"""

from __future__ import annotations

import argparse

import pandas as pd

from analysis.collect import collect
from micropush.summary import summary_table


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("roots", nargs="+", help="run or sweep directories")
    p.add_argument("--by", default="flow,controller,curve", help="grouping columns (comma-separated)")
    p.add_argument("--markdown", action="store_true", help="print a Markdown table")
    args = p.parse_args()
    df = collect(*args.roots)
    by = [c for c in args.by.split(",") if c]
    for extra in ("controller.flow_model",):
        if extra in df.columns and df[extra].notna().any() and extra not in by:
            df[extra] = df[extra].fillna("-")
            by.append(extra)
    table = summary_table(df, by).reset_index().rename(columns={"controller.flow_model": "flow model"})
    # "-" where a value does not apply (a PID has no solver fallbacks; no success, no time)
    counts = ("n", "failures", "truncations", "fallbacks")
    shown = table.apply(lambda col: col.map(lambda v: "-" if pd.isna(v) else f"{v:.0f}" if col.name in counts
                                            else f"{v:.3f}" if isinstance(v, float) else v))
    if args.markdown:
        print(shown.to_markdown(index=False))
    else:
        print(shown.to_string(index=False))


if __name__ == "__main__":
    main()
