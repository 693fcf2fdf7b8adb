#!/usr/bin/env python3
"""Prints the summary tables of docs/bench.md from the bench's CSV files.

usage: tools/bench_tables.py [DIR]   (default docs/bench; written by uvdar-bench --out DIR)

One table per scenario: each row a distance step and transmitter, each column a detector
mode, each cell "worst presence of the transmitter's signals / error rate" ("-" when
nothing was decoded), then the worst false-ID rate of each mode. A run over several
variants (uvdar-bench --variants N; the CSV's stat column) gives both figures as
"worst (median)" over the variants. Paste the output over the "Current results" tables.
"""
import csv
import os
import sys

ORDER = ["range-1000us", "range-500us", "heading", "night", "swarm", "drift-drops", "desert"]


def worst_presence(cell):
    values = [float(part.split(":")[1]) for part in cell.split(";") if ":" in part]
    return min(values) if values else 0.0


def error_text(r):
    return "-" if int(r["entries"]) == 0 or r["error_rate"] == "-" else f"{float(r['error_rate']):.3f}"


def table(path):
    rows = list(csv.DictReader(open(path)))
    stats = "stat" in rows[0]
    variants = max(int(r.get("variants") or 1) for r in rows)
    worst_rows = [r for r in rows if not stats or r["stat"] == "worst"]
    median_rows = {(r["mode"], r["step"], r["transmitter"]): r for r in rows if stats and r["stat"] == "median"}
    both = stats and variants > 1
    modes = list(dict.fromkeys(r["mode"] for r in worst_rows))
    keys = list(dict.fromkeys((r["step"], r["transmitter"]) for r in worst_rows))
    by = {(r["mode"], r["step"], r["transmitter"]): r for r in worst_rows}
    name = worst_rows[0]["scenario"]
    what = (f"worst (median) over {variants} variants of the presence of its signals / error rate"
            if both else "worst presence of its signals / error rate")
    out = [f"**{name}** ({what}; one row per step and transmitter)", ""]
    out.append("| distance m | tx | " + " | ".join(modes) + " |")
    out.append("|---|---|" + "---|" * len(modes))
    for step, tx in keys:
        cells = []
        for m in modes:
            r = by.get((m, step, tx))
            if r is None:
                cells.append("")
                continue
            cell = f"{worst_presence(r['presence_per_signal']):.2f}"
            med = median_rows.get((m, step, tx))
            if both and med is not None:
                cell += f" ({worst_presence(med['presence_per_signal']):.2f})"
            cell += " / " + error_text(r)
            if both and med is not None:
                cell += f" ({error_text(med)})"
            cells.append(cell)
        distance = float(by[(modes[0], step, tx)]["distance_m"])
        out.append(f"| {distance:.1f} | {tx} | " + " | ".join(cells) + " |")
    worst = {m: max(float(r["false_ids_per_s"]) for r in worst_rows if r["mode"] == m) for m in modes}
    out.append("")
    if both:
        med = {m: max(float(r["false_ids_per_s"]) for r in median_rows.values() if r["mode"] == m) for m in modes}
        out.append("false IDs per second, worst step, worst (median) over the variants: " +
                   ", ".join(f"{m} {worst[m]:.2f} ({med[m]:.2f})" for m in modes))
    else:
        out.append("false IDs per second, worst step: " + ", ".join(f"{m} {worst[m]:.2f}" for m in modes))
    return "\n".join(out)


def main():
    directory = sys.argv[1] if len(sys.argv) > 1 else "docs/bench"
    names = [n for n in ORDER if os.path.exists(os.path.join(directory, n + ".csv"))]
    # (<scenario>-com.csv holds a scenario's message figures, tabled in docs/com.md.)
    names += sorted(f[:-4] for f in os.listdir(directory)
                    if f.endswith(".csv") and not f.endswith("-com.csv") and f[:-4] not in names)
    print("\n\n".join(table(os.path.join(directory, n + ".csv")) for n in names))


if __name__ == "__main__":
    main()
