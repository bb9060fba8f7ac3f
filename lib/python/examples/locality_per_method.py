#!/usr/bin/env python3
"""Locality per method: random edits with every comparison method, each method's share of the displacement
outside the edited measurement's home parts and their rings, as a box plot (PNG) and the summary table (CSV).

The edits are the report's Fig. 15 (the same seed, the same edits, the same numbers as
`partface experiment random-edits`).

    PYTHONPATH=build/python python3 lib/python/examples/locality_per_method.py \\
        out/report/model.h5 data/ict/manifest.csv --count 100 --out out/locality_per_method.png
"""
import argparse
import collections
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt  # noqa: E402

import partface  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("model")
    p.add_argument("manifest", help="the manifest the model was built from")
    p.add_argument("--count", type=int, default=100, help="edits per method")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--methods", default="ours-local,global,splocs-local,cpca")
    p.add_argument("--out", default="locality_per_method.png")
    a = p.parse_args(argv)

    def progress(stage, done, total):
        if total and done == total:
            print(f"[{stage}] done", file=sys.stderr)

    methods = partface.Methods(a.model, a.manifest, a.methods.split(","), progress=progress)
    result = methods.random_edits(count=a.count, seed=a.seed, progress=progress)
    share = collections.defaultdict(list)
    for row in result["rows"]:
        share[row["method"]].append(100.0 * row["share_outside"])

    out = pathlib.Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    names = methods.names
    ax.boxplot([share[n] for n in names], labels=names, showmeans=True)
    ax.set_ylabel("displacement outside the home parts (%)")
    ax.set_title(f"Locality of {a.count} random edits per method")
    ax.tick_params(axis="x", rotation=20)
    fig.tight_layout()
    fig.savefig(out)
    out.with_suffix(".csv").write_text(result["summary_csv"])
    for n in names:
        print(f"{n:>20s}: mean share outside {sum(share[n]) / len(share[n]):6.2f}%")
    print(f"wrote {out} and {out.with_suffix('.csv')}")


if __name__ == "__main__":
    main()
