#!/usr/bin/env python3
"""Writes the results page from the summary.json files of the paper's studies.

    scripts/paper_results_table.py RESULTS_DIR OUTPUT.md [--quick] [--variant opencmiss]

The summary and the plots (PNG) of every run in RESULTS_DIR are copied next
to OUTPUT.md under results/ (RUN.summary.json, RUN_*.png), those of the
OpenCMISS-compatible variant (prm/paper/opencmiss/) under results/opencmiss/;
the page is then written from all summaries kept there, so that runs done at
different times (one study again, the others kept; the default studies and
the variant) make one page. Every number of every summary goes into a table,
one per figure, with the variant's table below the default one.
"""
import json
import os
import shutil
import sys


def fmt(v):
    if v is None:
        return "n/a"
    if isinstance(v, list):
        return ", ".join(fmt(x) for x in v)
    if isinstance(v, float):
        return "%.4g" % v
    return str(v)


VARIANT_DIR = "opencmiss"


def keep_runs(results_dir, figure_dir):
    """Copies the summaries and plots of the runs in @p results_dir to @p figure_dir."""
    os.makedirs(figure_dir, exist_ok=True)
    # The runs of RESULTS_DIR replace what was kept of them.
    for run in os.listdir(results_dir):
        run_dir = os.path.join(results_dir, run)
        if not os.path.isfile(os.path.join(run_dir, "summary.json")):
            continue
        for name in os.listdir(figure_dir):
            if name.startswith(run + "_") and name.endswith(".png") or name == run + ".summary.json":
                os.remove(os.path.join(figure_dir, name))
        shutil.copy(os.path.join(run_dir, "summary.json"), os.path.join(figure_dir, run + ".summary.json"))
        for name in os.listdir(run_dir):
            if name.endswith(".png"):
                shutil.copy(os.path.join(run_dir, name), os.path.join(figure_dir, "%s_%s" % (run, name)))


def kept_runs(figure_dir):
    if not os.path.isdir(figure_dir):
        return []
    return sorted(n[:-len(".summary.json")] for n in os.listdir(figure_dir) if n.endswith(".summary.json"))


def figure_of(run):
    return "half_sarcomere" if run.startswith("half_sarcomere") else run.split("_")[0]


def figure_tables(figure, members, figure_dir, link_dir):
    """The tables and plots of the runs @p members of one figure."""
    lines = []
    summaries = {}
    recovered = []
    for run in members:
        with open(os.path.join(figure_dir, run + ".summary.json")) as f:
            summaries[run] = json.load(f)
        if summaries[run].pop("_recovered", None):
            recovered.append(run)
    keys = []
    for s in summaries.values():
        keys += [k for k in s if k not in keys]
    if any(isinstance(summaries[r].get(k), list) for r in members for k in keys):
        for run in members:
            lines += ["`%s`:" % run, "", "| key | values |", "|---|---|"]
            lines += ["| %s | %s |" % (k, fmt(v)) for k, v in summaries[run].items()]
            lines.append("")
    else:
        lines.append("| key | " + " | ".join(r.replace(figure + "_", "") for r in members) + " |")
        lines.append("|---|" + "---|" * len(members))
        for k in keys:
            lines.append("| %s | %s |" % (k, " | ".join(fmt(summaries[r].get(k)) for r in members)))
        lines.append("")
    if figure == "fig10" and {"fig10_twitch_ser6", "fig10_twitch_ser6a"} <= set(members):
        ser6 = summaries["fig10_twitch_ser6"].get("active_peak_nominal_stress_N_per_cm2")
        ser6a = summaries["fig10_twitch_ser6a"].get("active_peak_nominal_stress_N_per_cm2")
        if ser6 and ser6a:
            lines += ["Peak active stress of SER·6a relative to SER·6: %.4g." % (ser6a / ser6), ""]
    if recovered:
        lines += ["Kept to 4 significant digits only (their run directories were not kept): " +
                  ", ".join("`%s`" % r for r in recovered) + ".", ""]
    for run in members:
        for name in sorted(os.listdir(figure_dir)):
            if name.startswith(run + "_") and name.endswith(".png"):
                lines.append("![%s](%s/%s)" % (run, link_dir, name))
    lines.append("")
    return lines


def main(argv):
    results_dir, output = argv[1], argv[2]
    quick = "--quick" in argv
    variant = "--variant" in argv
    figure_dir = os.path.join(os.path.dirname(os.path.abspath(output)), "results")
    variant_dir = os.path.join(figure_dir, VARIANT_DIR)
    keep_runs(results_dir, variant_dir if variant else figure_dir)
    runs, variant_runs = kept_runs(figure_dir), kept_runs(variant_dir)
    lines = ["# Results of the paper's studies", ""]
    lines.append("Written by `scripts/run-paper-studies`%s from the summaries of `prm/paper/` "
                 "(Heidlauf & Roehrle 2014, Figs. 6-10, Table 3) and `prm/cell/half_sarcomere_twitch.prm`. "
                 "Stresses are nominal, N/cm^2, total (passive included) unless a key says `active`. "
                 "Below each figure's table, that of the OpenCMISS-compatible variant "
                 "(`prm/paper/opencmiss/`, `scripts/run-paper-studies --variant opencmiss`): the same "
                 "studies with the choices of the paper's own code that doc/paper_comparison.md supports."
                 % (" --quick (reduced resolution: not the paper's numbers)" if quick else ""))
    lines.append("")
    groups, variant_groups = {}, {}
    for run in runs:
        groups.setdefault(figure_of(run), []).append(run)
    for run in variant_runs:
        variant_groups.setdefault(figure_of(run), []).append(run)
    for figure in sorted(set(groups) | set(variant_groups)):
        lines += ["## " + figure, ""]
        if figure in groups:
            lines += figure_tables(figure, groups[figure], figure_dir, "results")
        if figure in variant_groups:
            lines += ["### %s, OpenCMISS-compatible variant" % figure, ""]
            lines += figure_tables(figure, variant_groups[figure], variant_dir, "results/" + VARIANT_DIR)
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    expected = lambda d: sorted(n[:-4] for n in os.listdir(os.path.join(root, d)) if n.endswith(".prm"))
    missing = [m for m in expected("prm/paper") + ["half_sarcomere_twitch"] if m not in runs]
    missing_variant = [m for m in expected("prm/paper/opencmiss") if m not in variant_runs]
    if missing or missing_variant:
        lines += ["## Not in this page", ""]
        if missing:
            lines += ["No summary was found for: " + ", ".join("`%s`" % m for m in missing) +
                      ". Run them with `scripts/run-paper-studies --only 'NAME*'`.", ""]
        if missing_variant:
            lines += ["No summary of the OpenCMISS-compatible variant was found for: " +
                      ", ".join("`%s`" % m for m in missing_variant) +
                      ". Run them with `scripts/run-paper-studies --variant opencmiss --only 'NAME*'`.", ""]
    with open(output, "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(sys.argv)
