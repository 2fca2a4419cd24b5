"""Collect every `episodes.csv` (or a published study's `episodes.parquet`) under run directories
into one tidy table; the jobs that failed; what a study swept; a contender's method."""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import sys
from pathlib import Path

import pandas as pd

from micropush.resume_store import read_status

MANIFEST = "manifest.json"
ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "analysis" / "results"  # the committed tidy results every table and figure is drawn from
CONTENDERS = ROOT / "conf" / "contender"  # the stress studies' controllers, their labels and order


def refuse(message: str) -> None:
    print(f"micropush: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def manifest(path: Path, study: str, rows: int) -> dict:
    """What a published results file must be: its study, name, rows and bytes (sha256)."""
    return {"study": study, "file": path.name, "rows": int(rows), "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}


def write_manifest(path: Path, study: str, rows: int) -> Path:
    from micropush.atomic import atomic

    text = json.dumps(manifest(path, study, rows), indent=2) + "\n"
    return atomic(path.parent / MANIFEST, lambda tmp: Path(tmp).write_text(text))


# a training's logs, published into one folder per training, under one manifest listing each
TRAINING_LOGS = ("eval.csv", "validation.csv", "validation_reference.csv", "eval_reference.csv")


def write_training_manifest(folder: Path, study: str) -> Path:
    """One training's published logs (TRAINING_LOGS present in `folder`) under one manifest: each
    file's name, rows and sha256, as a study's episode file has."""
    from micropush.atomic import atomic

    files = [manifest(folder / n, study, len(pd.read_csv(folder / n))) for n in TRAINING_LOGS if (folder / n).exists()]
    text = json.dumps({"study": study, "files": files}, indent=2) + "\n"
    return atomic(folder / MANIFEST, lambda tmp: Path(tmp).write_text(text))


def read_published(f: Path) -> pd.DataFrame:
    """A results file, checked against the manifest beside it where there is one (a published
    study's): a short, corrupt, edited or foreign file is refused in one line naming it."""
    try:
        df = (pd.read_parquet(f) if f.suffix == ".parquet" else pd.read_csv(f)).reset_index(drop=True)
    except Exception as e:  # noqa: BLE001 - any unreadable file gets the same one line
        refuse(f"{f} cannot be read as a results file ({type(e).__name__}: {str(e).splitlines()[0][:120] if str(e) else ''}); "
               "restore it (git checkout) or republish its study")
    listed = f.parent / MANIFEST
    if listed.exists():
        top = json.loads(listed.read_text())
        # a study's episode file: the manifest is its entry; a training's logs: one entry per file
        want = next((e for e in top.get("files", [top]) if e.get("file") == f.name), {})
        if top.get("files") is not None and not want:
            refuse(f"{f} is not allowed: its folder's {MANIFEST} does not list it (a foreign file); remove it or "
                   f"republish study {top.get('study')}")
        got = manifest(f, want.get("study", ""), len(df))
        if want.get("file") == f.name and (got["rows"], got["sha256"]) != (want.get("rows"), want.get("sha256")):
            refuse(f"{f} is not the file its {MANIFEST} lists ({got['rows']} rows against {want.get('rows')}, or other "
                   f"bytes): truncated, corrupt or replaced; restore it (git checkout) or republish study "
                   f"{want.get('study')}")
    return df


def collect(*roots: str | Path) -> pd.DataFrame:
    """Concatenate the episodes.csv / episodes.parquet files found under `roots`; adds a `run_dir` column."""
    frames = []
    for root in roots:
        files = sorted([*Path(root).rglob("episodes.csv"), *Path(root).rglob("episodes.parquet")])
        for f in files:
            status = read_status(f.parent)
            if status is not None and not status.get("complete", True):
                # a run in progress or interrupted (micropush.resume_store): its rows are not a result yet
                print(f"left out {f.parent}: incomplete ({status.get('done')} of {status.get('of')} episodes; "
                      "rerun its command with eval.resume=true to finish it)", file=sys.stderr)
                continue
            # a parquet file may carry the index it was written with: rows align by position here
            df = read_published(f)
            frames.append(pd.concat([pd.DataFrame({"run_dir": [str(f.parent)] * len(df)}), df], axis=1))
    if not frames:
        raise SystemExit(f"no episodes.csv under {', '.join(map(str, roots))}")
    return pd.concat(frames, ignore_index=True)


def swept(study: str, key: str) -> list[str]:
    """The values of `key` that the study's experiment (conf/experiment/<study>.yaml) sweeps, in its
    order: what the study ran is what its tables and figures list."""
    from omegaconf import OmegaConf

    params = OmegaConf.load(ROOT / "conf" / "experiment" / f"{study}.yaml").hydra.sweeper.params
    return [v.strip() for v in str(params[key]).split(",")]


FAILED_COLUMNS = ["job", "controller", "curve", "overrides", "reason"]


def failed_jobs(roots) -> pd.DataFrame:
    """The jobs that left an error.txt, one row each: the job's directory name, its controller and
    curve, its own overrides (`overrides.yaml`: whatever keys its sweep varied, a contender, a
    flow scale, an alpha, a snapshot) and the last line of its reason; a published study's
    failed.csv is read back as it is."""
    from omegaconf import OmegaConf

    rows = []
    for root in roots:
        for listed in sorted(Path(root).rglob("failed.csv")):  # a published study's record of its failed jobs
            rows += pd.read_csv(listed).to_dict("records")
        for err in sorted(Path(root).rglob("error.txt")):
            job, hydra_dir = err.parent, err.parent / ".hydra"
            row = {"job": job.name, "overrides": "", "reason": ""}
            if (hydra_dir / "hydra.yaml").exists():
                choices = OmegaConf.load(hydra_dir / "hydra.yaml").hydra.runtime.choices
                row.update(controller=choices.get("controller"), curve=choices.get("curve"))
            else:  # only the directory's name, N_controller_curve
                parts = job.name.split("_")
                row.update(controller="_".join(parts[1:-1]) or None, curve=parts[-1] if len(parts) >= 3 else None)
            if (hydra_dir / "overrides.yaml").exists():
                row["overrides"] = " ".join(map(str, OmegaConf.load(hydra_dir / "overrides.yaml")))
            lines = [line.strip() for line in err.read_text().splitlines() if line.strip()]
            row["reason"] = lines[-1] if lines else ""
            rows.append(row)
    return pd.DataFrame(rows, columns=FAILED_COLUMNS)


# the stress studies' reference contenders (conf/contender): the paper-flow MPC, and the MPC given
# the residual's chance, its own parameters tuned under the same stress
BASE = "mpc"
TUNED = "mpc_stress"


def method_of(contender: str) -> str:
    """A contender's method: its name without the training-seed suffix (stress_a030_s2 -> stress_a030)."""
    return re.sub(r"_s\d+$", "", contender)


def method_labels(contenders: Path = CONTENDERS) -> dict[str, str]:
    """Each method of conf/contender -> its label, in the methods' `order`: the stress studies'
    rows and colours. A contender's YAML is read as data (its `contender` node), not composed."""
    import yaml

    seen: dict[str, tuple[str, int, str]] = {}
    for f in sorted(contenders.glob("*.yaml")):
        node = (yaml.safe_load(f.read_text()) or {}).get("contender") or {}
        if node.get("name") != f.stem or not isinstance(node.get("label"), str) or not isinstance(node.get("order"), int):
            raise ValueError(f"{f}: contender.name must be {f.stem!r}, with a label (text) and an order (integer)")
        method, mine = method_of(f.stem), (node["label"], node["order"], f.name)
        if method in seen and seen[method][:2] != mine[:2]:
            raise ValueError(f"{f.name}: label {mine[0]!r}, order {mine[1]} differ from {seen[method][2]}'s "
                             f"({seen[method][0]!r}, {seen[method][1]}): the runs of method {method} share one")
        seen[method] = mine
    orders = sorted((order, method) for method, (_, order, _) in seen.items())
    for (a, m), (b, n) in zip(orders, orders[1:]):
        if a == b:
            raise ValueError(f"methods {m} and {n} of {contenders} share order {a}: each method has its own place")
    return {method: seen[method][0] for _, method in orders}


def labelled(df: pd.DataFrame, labels: dict[str, str]) -> pd.DataFrame:
    """`df` with its `method` column (from `contender`); refuses a contender whose method has no
    label in `labels`, rather than leaving its rows out of the table."""
    df = df.assign(method=df.contender.map(method_of))
    unknown = sorted(set(df.method) - set(labels))
    if unknown:
        raise ValueError(f"method {unknown[0]!r} of the rows has no contender in conf/contender (known: "
                         f"{', '.join(labels)}): add its conf/contender/<name>.yaml with its label and order")
    return df


def steps_label(rows: pd.DataFrame) -> str:
    if "policy.steps" not in rows or rows["policy.steps"].isna().all():
        return "-"
    steps = rows.groupby("contender")["policy.steps"].first()
    total = rows.groupby("contender")["policy.total_steps"].first()
    # a snapshot whose sidecar does not say its total (one exported before it carried the config)
    return ", ".join(f"{int(s) // 1000}k" + (" of ?" if pd.isna(t) else "" if s >= t else f" of {int(t) // 1000}k")
                     for s, t in zip(steps, total))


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
