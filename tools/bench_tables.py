#!/usr/bin/env python3
"""Prints the summary tables of docs/bench.md from the bench's CSV files.

usage: tools/bench_tables.py [DIR]   (default docs/bench; written by uvdar-bench --out DIR)

One table per scenario: each row a distance step and transmitter, each column a detector
mode, each cell "worst presence of the transmitter's signals / error rate" ("-" when
nothing was decoded), then the worst false-ID rate of each mode. A run over several
variants (uvdar-bench --variants N; the CSV's stat column) gives both figures as
"worst (median)" over the variants. Paste the output over the "Current results" tables.

Where the CSV has the position columns (bench/pose_scoring.hpp) and a transmitter's
positions were scored, a second table follows: per step, transmitter and mode, over the
frames with two or more of its LEDs decoded, the distance error (median, 95th percentile,
%) and the heading error (median, 95th percentile, deg, over the frames whose heading was
known), then the frames with one LED: their distance error median; "worst (median)" over
the variants as above.
"""
import csv
import os
import sys

ORDER = ["range-1000us", "range-500us", "heading", "night", "swarm", "drift-drops", "desert", "sensitivity"]


def worst_presence(cell):
    values = [float(part.split(":")[1]) for part in cell.split(";") if ":" in part]
    return min(values) if values else 0.0


def error_text(r):
    return "-" if int(r["entries"]) == 0 or r["error_rate"] == "-" else f"{float(r['error_rate']):.3f}"


def snr_text(r):
    """The row's LEDs' integrated SNR (bench/snr_scoring.hpp): median [lowest-highest]."""
    med, lo, hi = (r.get(k) for k in ("snr_median", "snr_min", "snr_max"))
    if med in (None, "", "-"):
        return "-"
    if lo == hi or float(hi) - float(lo) < 0.05:
        return f"{float(med):.1f}"
    return f"{float(med):.1f} [{float(lo):.1f}-{float(hi):.1f}]"


def thresholds(modes, keys, by, median_rows, both):
    """Where presence first reaches 0.5 and 0.95 along the rows' SNR, per mode (the
    sensitivity scenario: one row per LED, each at its own SNR). Unrounded: a cell of 0.95 may be 0.947."""
    rows = sorted(keys, key=lambda k: float(by[(modes[0],) + k]["snr_median"]))
    out = ["SNR at which the presence (unrounded) first reaches 0.5 / 0.95 (in brackets: from where every higher SNR "
           "stays there), worst" + (" and median" if both else "") + " over the variants; lowest presence at "
           "SNR >= 6:", ""]
    out.append("| mode | stat | presence >= 0.5 | presence >= 0.95 | lowest presence at SNR >= 6 |")
    out.append("|---|---|---|---|---|")
    for m in modes:
        for stat, table_rows in (("worst", by), ("median", median_rows)) if both else (("run", by),):
            pts = [(float(table_rows[(m,) + k]["snr_median"]), worst_presence(table_rows[(m,) + k]["presence_per_signal"]))
                   for k in rows if (m,) + k in table_rows]
            cells = []
            for level in (0.5, 0.95):
                first = next((snr for snr, p in pts if p >= level), None)
                holds = None
                for snr, p in reversed(pts):
                    if p < level:
                        break
                    holds = snr
                cells.append("not reached" if first is None else
                             f"{first:g}" + ("" if holds == first else f" ({holds:g})" if holds else " (not held)"))
            above = [p for snr, p in pts if snr >= 6 - 1e-9]
            cells.append(f"{min(above):.2f}" if above else "-")
            out.append(f"| {m} | {stat} | " + " | ".join(cells) + " |")
    return out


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
    has_snr = "snr_median" in worst_rows[0]
    out = [f"**{name}** ({what}; one row per step and transmitter"
           + ("; SNR: the LEDs' integrated matched-filter SNR, median [range] over LEDs and variants" if has_snr else "")
           + ")", ""]
    out.append("| distance m | tx | " + ("SNR | " if has_snr else "") + " | ".join(modes) + " |")
    out.append("|---|---|" + ("---|" if has_snr else "") + "---|" * len(modes))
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
        first = by[(modes[0], step, tx)]
        distance = float(first["distance_m"])
        out.append(f"| {distance:.1f} | {tx} | " + (snr_text(first) + " | " if has_snr else "") + " | ".join(cells) + " |")
    worst = {m: max(float(r["false_ids_per_s"]) for r in worst_rows if r["mode"] == m) for m in modes}
    out.append("")
    if both:
        med = {m: max(float(r["false_ids_per_s"]) for r in median_rows.values() if r["mode"] == m) for m in modes}
        out.append("false IDs per second, worst step, worst (median) over the variants: " +
                   ", ".join(f"{m} {worst[m]:.2f} ({med[m]:.2f})" for m in modes))
    else:
        out.append("false IDs per second, worst step: " + ", ".join(f"{m} {worst[m]:.2f}" for m in modes))
    if "lingering_ids_per_s" in worst_rows[0]:  # CSVs written before the column have none
        linger = {m: max(float(r["lingering_ids_per_s"]) for r in worst_rows if r["mode"] == m) for m in modes}
        out.append("lingering IDs per second (an ID left at its LED's old place, at most max_missed frames; "
                   "bench/scoring.hpp), worst step: " + ", ".join(f"{m} {linger[m]:.2f}" for m in modes))
    if name == "sensitivity" and has_snr:
        out += [""] + thresholds(modes, keys, by, median_rows, both)
    pose = pose_table(name, modes, keys, by, median_rows, both)
    if pose:
        out += ["", pose]
    return "\n".join(out)


def figure(r, key, fmt="{:.1f}"):
    v = r.get(key)
    return "-" if v in (None, "", "-") else fmt.format(float(v))


def pose_table(name, modes, keys, by, median_rows, both):
    if "pose_frames" not in next(iter(by.values())):
        return ""
    def frames(r):
        return 0 if r is None else int(r["pose_frames"] or 0) + int(r["single_led_frames"] or 0)

    # A row some variant scored (the worst row's frames are the fewest over the variants).
    scored = [(step, tx) for step, tx in keys
              if any(frames(by.get((m, step, tx))) + frames(median_rows.get((m, step, tx))) > 0 for m in modes)]
    if not scored:
        return ""
    cols = [("pose_frames", "{:.0f}"), ("distance_error_median_pct", "{:.1f}"), ("distance_error_p95_pct", "{:.1f}"),
            ("heading_frames", "{:.0f}"), ("heading_error_median_deg", "{:.1f}"), ("heading_error_p95_deg", "{:.1f}"),
            ("single_led_frames", "{:.0f}"), ("single_led_distance_error_median_pct", "{:.1f}")]
    what = "worst (median) over the variants" if both else "one run"
    out = [f"**{name}** positions ({what}; frames with 2+ LEDs decoded: distance error %, heading error deg; "
           "frames with 1 LED apart)", "",
           "| distance m | tx | mode | 2+ LED frames | distance median % | p95 % | heading frames | heading median deg "
           "| p95 deg | 1 LED frames | 1 LED distance median % |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for step, tx in scored:
        for m in modes:
            r = by.get((m, step, tx))
            if r is None:
                continue
            med = median_rows.get((m, step, tx))
            cells = []
            for key, fmt in cols:
                cell = figure(r, key, fmt)
                if both and med is not None:
                    cell += f" ({figure(med, key, fmt)})"
                cells.append(cell)
            out.append(f"| {float(r['distance_m']):.1f} | {tx} | {m} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main():
    directory = sys.argv[1] if len(sys.argv) > 1 else "docs/bench"
    names = [n for n in ORDER if os.path.exists(os.path.join(directory, n + ".csv"))]
    # (<scenario>-com.csv holds a scenario's message figures, tabled in docs/com.md;
    # <scenario>-reacq.csv its re-acquisition events, in docs/bench.md by hand.)
    names += sorted(f[:-4] for f in os.listdir(directory)
                    if f.endswith(".csv") and not f.endswith(("-com.csv", "-reacq.csv")) and f[:-4] not in names)
    print("\n\n".join(table(os.path.join(directory, n + ".csv")) for n in names))


if __name__ == "__main__":
    main()
