#!/usr/bin/env python3
"""Figures and a one-page report for `jampack report` (Debian's python3-matplotlib, numpy).

usage: report.py OUT/data/index.json OUT

Reads the index written by `jampack report` (the sweep's fits from each sweep.json, and one
analysis directory per state with analysis.json, forces_normal_linear.csv, chain_segments.csv)
and writes into OUT:
  fig1_stress_coordination.{png,svg}  p vs phi - phi_c (log-log, fit) and Z' vs phi (phi_c marked)
  fig2_force_distribution.{png,svg}   P(f/<f>) at several stresses, log scale, exponential and Gaussian fits
  fig2_participation.{png,svg}        participation number vs pressure
  fig3_force_chains.{png,svg}         3-D force chains at the lowest and highest stress, coloured by force
  fig4_dos.{png,svg}                  (report --dos) D(omega) at several stresses, omega* against Z' - 6
  report.md, report.html              fitted numbers next to the seed paper's
Exit status non-zero with one line on stderr when an input is missing or malformed.
"""
import csv
import html
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import cm, colors  # noqa: E402

# Seed paper (Makse, Johnson & Schwartz 2000; physics.md section 6) and theory for comparison.
PAPER = {
    "phi_c_frictionless": "0.634(4)",
    "beta_frictionless": "2.0(2) (paper, DEM)",
    "beta_hertz_theory": "1.5 (Hertz: p ~ delta^(3/2))",
    "theta_frictionless": "0.94(5) (paper); 0.5 (O'Hern et al. 2003)",
    "z_c_frictionless": "6",
    "pi_saturation": "0.62 (above 2.1 MPa)",
}


def fail(msg):
    sys.stderr.write("report.py: error: %s\n" % msg)
    sys.exit(1)


def read_csv(path):
    """Numeric table with '#' comments and one header line -> (names, 2-D array)."""
    if not os.path.exists(path):
        fail("%s: missing" % path)
    with open(path) as f:
        lines = [ln for ln in f if not ln.startswith("#")]
    if not lines:
        fail("%s: empty table" % path)
    names = [c.strip() for c in lines[0].split(",")]
    rows = [[float(v) for v in r] for r in csv.reader(lines[1:]) if r]
    data = np.array(rows, dtype=float).reshape(-1, len(names))
    return names, data


def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        fail("%s: %s" % (path, e))


# The four figures of the report: (file stem, caption).
FIGURES = [("fig1_stress_coordination", "Fig. 1: stress and coordination vs packing fraction"),
           ("fig2_force_distribution", "Fig. 2a: force distribution at several stresses"),
           ("fig2_participation", "Fig. 2c: participation number vs stress"),
           ("fig3_force_chains", "Fig. 3: percolating force chains")]


def write_atomic(path, text):
    """Write text to path through a temporary file and a rename (never a partial file)."""
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def save(fig, out, name):
    for ext in ("png", "svg"):
        path = os.path.join(out, "%s.%s" % (name, ext))
        fig.savefig(path + ".tmp", format=ext, dpi=130, bbox_inches="tight")
        os.replace(path + ".tmp", path)
    plt.close(fig)


def fig1_dem(pk, out):
    """The DEM protocol: sigma_zz and p against phi at the settled states, Z against phi."""
    rows = pk["dem"]["rows"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.4))
    t = [r for r in rows if r["stage"] == "target"]
    un = [r for r in rows if r["stage"] == "unjammed"]
    phi = np.array([r["phi"] for r in t])
    a.semilogy(phi, [r["sigma_zz"] for r in t], "o-", ms=5, label=r"$\sigma_{zz}$ (targets)")
    a.semilogy(phi, [r["pressure"] for r in t], "s--", ms=4, label="p")
    b.plot([r["phi"] for r in rows if r["stage"] != "unjammed"], [r["z_mean"] for r in rows if r["stage"] != "unjammed"],
           "o-", ms=5, label="Z (all grains)")
    if un:
        for ax in (a, b):
            ax.axvline(un[0]["phi"], color="grey", ls=":", lw=1)
        b.text(un[0]["phi"], b.get_ylim()[1], r" $\phi_c$ (unjammed)", va="top", color="grey")
    b.axhline(4.0, color="k", ls="--", lw=0.8, label="$Z_c$ = 4 (frictional isostatic)")
    a.set_xlabel(r"packing fraction $\phi$")
    a.set_ylabel("stress [Pa]")
    a.set_title(r"(a) uniaxial stress vs density (DEM, friction)")
    a.legend(fontsize=8)
    a.grid(True, which="both", alpha=0.3)
    b.set_xlabel(r"packing fraction $\phi$")
    b.set_ylabel("coordination Z")
    b.set_title("(b) coordination vs density")
    b.legend(fontsize=8)
    b.grid(True, alpha=0.3)
    save(fig, out, "fig1_stress_coordination")


def stress_of(st):
    """The stress a state is labelled by: sigma_zz for DEM runs (the paper's), else p."""
    return st["sigma_zz_pa"] if st.get("dem") else st["pressure_pa"]


def fig1(packings, out):
    if packings[0].get("dem"):
        return fig1_dem(packings[0], out)
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.4))
    for pk in packings:
        sw = pk["sweep"]
        phi_c = sw.get("phi_c")
        rows = sw.get("rows", [])
        phi = np.array([r["phi"] for r in rows])
        p = np.array([r["pressure"] for r in rows])
        z = np.array([r["z_nonrattler"] for r in rows])
        label = pk["name"]
        if phi_c is not None and len(phi):
            dphi = phi - phi_c
            ok = dphi > 0
            a.loglog(dphi[ok], p[ok], "o", ms=4, label="%s" % label)
            fit = sw.get("fit_p_fixed") or {}
            if fit.get("ok"):
                x = np.logspace(np.log10(dphi[ok].min()), np.log10(dphi[ok].max()), 50)
                a.loglog(x, fit["prefactor"] * x ** fit["exponent"], "-", lw=1,
                         label=r"fit $\beta$ = %.3f $\pm$ %.3f" % (fit["exponent"], fit["exponent_error"]))
        b.plot(phi, z, "o-", ms=4, lw=0.8, label=label)
        fz = sw.get("fit_z") or {}
        if fz.get("ok") and phi_c is not None and len(phi):
            n_kept = rows[0]["nonrattlers"]
            z_iso = 2.0 * (3.0 * (n_kept - 1) + 1) / n_kept
            x = np.linspace(phi_c, phi.max(), 200)
            b.plot(x, z_iso + fz["prefactor"] * (x - phi_c) ** fz["exponent"], "-", lw=1,
                   label=r"$Z_{iso} + A(\phi-\phi_c)^\theta$, $\theta$ = %.3f" % fz["exponent"])
        if phi_c is not None:
            b.axvline(phi_c, color="grey", ls=":", lw=1)
    b.axhline(6.0, color="k", ls="--", lw=0.8, label="$Z_c$ = 6 (isostatic)")
    if packings and packings[0]["sweep"].get("phi_c") is not None:
        b.text(packings[0]["sweep"]["phi_c"], b.get_ylim()[1], r" $\phi_c$", va="top", color="grey")
    a.set_xlabel(r"$\phi - \phi_c$")
    a.set_ylabel("pressure p [Pa]")
    a.set_title(r"(a) stress vs density: $p = A(\phi-\phi_c)^\beta$")
    a.legend(fontsize=7)
    a.grid(True, which="both", alpha=0.3)
    b.set_xlabel(r"packing fraction $\phi$")
    b.set_ylabel("coordination Z' (non-rattlers)")
    b.set_title(r"(b) coordination vs density")
    b.legend(fontsize=7)
    b.grid(True, alpha=0.3)
    save(fig, out, "fig1_stress_coordination")


def pick_states(states, k=4):
    """Up to k states spread over the pressure range (lowest and highest included)."""
    order = sorted(range(len(states)), key=lambda i: stress_of(states[i]))
    if len(order) <= k:
        return [states[i] for i in order]
    idx = np.unique(np.round(np.linspace(0, len(order) - 1, k)).astype(int))
    return [states[order[i]] for i in idx]


def fig2(pk, out):
    fig, ax = plt.subplots(figsize=(6.2, 4.8))
    chosen = pick_states(pk["states"])
    for n, st in enumerate(chosen):
        an = read_json(os.path.join(st["analysis"], "analysis.json"))
        _, h = read_csv(os.path.join(st["analysis"], "forces_normal_linear.csv"))
        shift = 10.0 ** (-n)  # shift down for clarity, as in the paper's Fig. 2
        x, P, count = h[:, 2], h[:, 3], h[:, 4]
        ok = count > 0
        line, = ax.semilogy(x[ok], P[ok] * shift, "o", ms=4,
                            label="%s = %.3g Pa (x%g)" % ("σ_zz" if st.get("dem") else "p", stress_of(st), shift))
        fits = an["forces"]["normal"]
        xx = np.linspace(0, x.max(), 200)
        e = fits["exponential_tail"]
        if e.get("valid"):
            xe = xx[xx >= an["options"]["tail_from"]]
            ax.semilogy(xe, e["amplitude"] * np.exp(-e["rate"] * xe) * shift, "-", color=line.get_color(), lw=1)
        g = fits["gaussian"]
        if g.get("valid"):
            ax.semilogy(xx, g["amplitude"] * np.exp(-(xx - g["centre"]) ** 2 / (2 * g["width"] ** 2)) * shift,
                        "--", color=line.get_color(), lw=1)
    ax.set_xlabel(r"$f / \langle f \rangle$")
    ax.set_ylabel(r"$P(f/\langle f\rangle)$ (shifted)")
    ax.set_title("force distribution: exponential (solid) and Gaussian (dashed) fits")
    ax.set_ylim(bottom=1e-6)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    save(fig, out, "fig2_force_distribution")

    fig, ax = plt.subplots(figsize=(6.2, 4.4))
    sts = sorted(pk["states"], key=stress_of)
    ax.semilogx([stress_of(s) for s in sts], [s["participation"] for s in sts], "o-", ms=4, label="normal forces")
    if pk.get("dem"):
        ax.semilogx([stress_of(s) for s in sts], [s["participation_total"] for s in sts], "s--", ms=4,
                    label="total (normal + tangential) forces")
    ax.axhline(0.62, color="grey", ls="--", lw=0.8, label="paper's saturation 0.62")
    ax.axhline(0.5, color="grey", ls=":", lw=0.8, label="exponential P(f): 1/2")
    ax.set_xlabel(r"$\sigma_{zz}$ [Pa]" if pk.get("dem") else "pressure p [Pa]")
    ax.set_ylabel(r"participation number $\Pi$")
    ax.set_title(r"(c) $\Pi = \langle f\rangle^2 / \langle f^2 \rangle$ vs stress")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    save(fig, out, "fig2_participation")


def fig3(pk, out):
    sts = sorted(pk["states"], key=stress_of)
    chosen = [sts[0], sts[-1]] if len(sts) > 1 else sts
    segs = []
    for st in chosen:
        _, s = read_csv(os.path.join(st["analysis"], "chain_segments.csv"))
        segs.append(s)
    fig = plt.figure(figsize=(11, 5.4))
    for n, (st, s) in enumerate(zip(chosen, segs)):
        ax = fig.add_subplot(1, len(chosen), n + 1, projection="3d")
        if len(s):
            tot = s[:, 8]
            norm = colors.Normalize(vmin=tot.min(), vmax=tot.max() if tot.max() > tot.min() else tot.min() * 1.001)
            cmap = cm.get_cmap("plasma")
            scale = 1e3  # mm
            for row in s:
                ax.plot([row[1] * scale, row[4] * scale], [row[2] * scale, row[5] * scale],
                        [row[3] * scale, row[6] * scale], color=cmap(norm(row[8])), lw=2.0)
            sm = cm.ScalarMappable(norm=norm, cmap=cmap)
            sm.set_array([])
            fig.colorbar(sm, ax=ax, shrink=0.6, pad=0.08, label="total force carried by the chain [N]")
        an = read_json(os.path.join(st["analysis"], "analysis.json"))
        L = np.array(an["box_m"]) * 1e3
        for a0 in (0, L[0]):  # box edges
            for b0 in (0, L[1]):
                ax.plot([a0, a0], [b0, b0], [0, L[2]], color="0.7", lw=0.6)
        for c0 in (0, L[2]):
            ax.plot([0, L[0], L[0], 0, 0], [0, 0, L[1], L[1], 0], [c0] * 5, color="0.7", lw=0.6)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_zlabel("z [mm]")
        ax.set_title("%s = %.3g Pa: %d percolating chains" % ("σ_zz" if st.get("dem") else "p", stress_of(st), st["chains"]),
                     fontsize=10)
    save(fig, out, "fig3_force_chains")


def fig4(pk, out):
    """D(omega) of a few states and omega* against Delta z = Z' - 6 (Silbert, Liu & Nagel 2005)."""
    sts = [s for s in pk["states"] if s.get("dos")]
    if not sts:
        return False
    sts.sort(key=lambda s: s["pressure_pa"])
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for st in pick_states(sts):
        names, d = read_csv(st["dos"]["file"])
        c = {n: k for k, n in enumerate(names)}
        w = (d[:, c["omega_lo_rad_s"]] + d[:, c["omega_hi_rad_s"]]) / 2
        a.plot(w, d[:, c["dos_s_per_rad"]], label="p = %.3g Pa" % st["pressure_pa"])
    a.set_xlabel(r"$\omega$ [rad/s]")
    a.set_ylabel(r"$D(\omega)$ [s/rad]")
    a.legend(fontsize=8)
    a.set_title("vibrational density of states")
    pts = [(s["dos"]["z_nonrattler"] - 6.0, s["dos"]["omega_star_rad_s"]) for s in sts
           if s["dos"]["z_nonrattler"] > 6.0 and s["dos"]["omega_star_rad_s"] > 0]
    if pts:
        x, y = zip(*pts)
        b.loglog(x, y, "o")
        ref = [y[0] * xx / x[0] for xx in x]
        b.loglog(x, ref, "--", label=r"$\omega^* \propto \Delta z$")
        b.legend(fontsize=8)
    b.set_xlabel(r"$\Delta z = Z' - 6$")
    b.set_ylabel(r"$\omega^*$ [rad/s]")
    b.set_title(r"characteristic frequency $\omega^*$")
    save(fig, out, "fig4_dos")
    return True


def fmt(v, e=None, digits=4):
    if v is None:
        return "-"
    if e is None:
        return "%.*g" % (digits, v)
    return "%.*g ± %.2g" % (digits, v, e)


PAPER_FRICTIONAL = {
    "phi_c (mu = 0.3)": "0.6284(2)",
    "Z_c": "4",
    "sigma ~ (phi - phi_c)^beta": "beta = 1.6(2)",
    "pi_saturation": "0.62 (above 2.1 MPa)",
    "P(f)": "exponential at low stress, Gaussian at high stress",
}


def state_table(states):
    """The per-state table, ordered by the stress the states are labelled by (stress_of): the
    labelling stress first (sigma_zz for DEM runs, p for sweeps), then the other."""
    dem = bool(states and states[0].get("dem"))
    first, second = (("σ_zz", "sigma_zz_pa"), ("p", "pressure_pa")) if dem else (("p", "pressure_pa"), ("σ_zz", "sigma_zz_pa"))
    rows = ["| state | φ | %s [Pa] | %s [Pa] | Z | Π | P(f) closer to | chains |" % (first[0], second[0]),
            "|---|---|---|---|---|---|---|---|"]
    for st in sorted(states, key=stress_of):
        rows.append("| %s | %.6f | %.4g | %.4g | %.3f | %.4f | %s | %d |" % (
            os.path.basename(st["state"]), st["phi"], st[first[1]], st[second[1]], st["z_mean"],
            st["participation"], st["better_fit"], st["chains"]))
    return rows


def report_md_dem(pk, out):
    rows = pk["dem"]["rows"]
    opts = pk["dem"].get("options", {})
    jam = next((r for r in rows if r["stage"] == "jammed"), None)
    un = next((r for r in rows if r["stage"] == "unjammed"), None)
    sts = sorted(pk["states"], key=stress_of)
    lines = ["# jampack report (DEM, the seed paper's protocol)", "",
             "Run: `%s` (N = %s, friction %s, restitution %s)" % (pk["sweep_dir"], opts.get("n", "-"), opts.get("friction", "-"),
                                                                   opts.get("restitution", "-")), "",
             "| quantity | this run | seed paper (frictional DEM, N = 10⁴) |", "|---|---|---|",
             "| φ just below jamming (unjammed) | %s | %s |" % (fmt(un["phi"] if un else None, None, 6), PAPER_FRICTIONAL["phi_c (mu = 0.3)"]),
             "| Z at jamming | %s | %s |" % (fmt(jam["z_mean"] if jam else None), PAPER_FRICTIONAL["Z_c"]),
             "| Π (normal) lowest / highest σ_zz | %s / %s | saturates at 0.62 |" % (fmt(sts[0]["participation"]), fmt(sts[-1]["participation"])),
             "| Π (total force) lowest / highest σ_zz | %s / %s | |" % (fmt(sts[0]["participation_total"]), fmt(sts[-1]["participation_total"])),
             "| P(f) lowest / highest σ_zz | %s / %s | %s |" % (sts[0]["better_fit"], sts[-1]["better_fit"], PAPER_FRICTIONAL["P(f)"]),
             ""]
    lines += ["## Figures", ""]
    for f, cap in FIGURES:
        lines += ["![%s](%s.png)" % (cap, f), ""]
    lines += ["## Per state", ""] + state_table(pk["states"])
    text = "\n".join(lines) + "\n"
    write_atomic(os.path.join(out, "report.md"), text)
    return lines, None


def report_md(packings, out):
    if packings[0].get("dem"):
        return report_md_dem(packings[0], out)
    lines = ["# jampack report", ""]
    lines.append("Sweep: `%s`" % packings[0]["sweep_dir"])
    lines.append("")
    lines.append("| packing | N | φ_c | β (φ_c fixed) | β (φ_c free) | θ | Z' at φ_c | Π lowest p | Π highest p |"
                 " P(f) lowest p | P(f) highest p |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for pk in packings:
        sw = pk["sweep"]
        fp, ff, fz = sw.get("fit_p_fixed") or {}, sw.get("fit_p_free") or {}, sw.get("fit_z") or {}
        sts = sorted(pk["states"], key=lambda s: s["pressure_pa"])
        z_c = sw["rows"][0]["z_nonrattler"] if sw.get("rows") else None
        lines.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            pk["name"], sw.get("n", "-"), fmt(sw.get("phi_c"), None, 6),
            fmt(fp.get("exponent"), fp.get("exponent_error")) if fp.get("ok") else "-",
            fmt(ff.get("exponent"), ff.get("exponent_error")) if ff.get("ok") else "-",
            fmt(fz.get("exponent"), fz.get("exponent_error")) if fz.get("ok") else "-",
            fmt(z_c), fmt(sts[0]["participation"]), fmt(sts[-1]["participation"]),
            sts[0]["better_fit"], sts[-1]["better_fit"]))
    lines += ["", "Seed paper (Makse, Johnson & Schwartz 2000) and theory, frictionless:", ""]
    lines.append("| quantity | reference |")
    lines.append("|---|---|")
    for k, v in PAPER.items():
        lines.append("| %s | %s |" % (k, v))
    lines += ["", "## Figures", ""]
    figs = list(FIGURES)
    if any(s.get("dos") for s in packings[0]["states"]):
        figs.append(("fig4_dos", "Fig. 4: vibrational density of states and omega* against Delta z"))
    for f, cap in figs:
        lines.append("![%s](%s.png)" % (cap, f))
        lines.append("")
    lines += ["## Per state (%s)" % packings[0]["name"], ""] + state_table(packings[0]["states"])
    text = "\n".join(lines) + "\n"
    write_atomic(os.path.join(out, "report.md"), text)
    return lines, figs


def report_html(lines, out):
    """Minimal HTML rendering of report.md (tables, headings, images)."""
    body, table = [], []

    def flush():
        if table:
            rows = [r for r in table if not set(r.replace("|", "").strip()) <= set("-")]
            body.append("<table border=1 cellpadding=4 style='border-collapse:collapse'>")
            for n, r in enumerate(rows):
                cells = [c.strip() for c in r.strip().strip("|").split("|")]
                tag = "th" if n == 0 else "td"
                body.append("<tr>" + "".join("<%s>%s</%s>" % (tag, html.escape(c), tag) for c in cells) + "</tr>")
            body.append("</table>")
            table.clear()

    for ln in lines:
        if ln.startswith("|"):
            table.append(ln)
            continue
        flush()
        if ln.startswith("## "):
            body.append("<h2>%s</h2>" % html.escape(ln[3:]))
        elif ln.startswith("# "):
            body.append("<h1>%s</h1>" % html.escape(ln[2:]))
        elif ln.startswith("!["):
            cap, src = ln[2:].split("](")
            body.append("<figure><img src='%s' style='max-width:100%%'><figcaption>%s</figcaption></figure>"
                        % (html.escape(src.rstrip(")")), html.escape(cap)))
        elif ln:
            body.append("<p>%s</p>" % html.escape(ln))
    flush()
    doc = "<!DOCTYPE html><html><head><meta charset='utf-8'><title>jampack report</title></head><body>%s</body></html>\n" % "\n".join(body)
    write_atomic(os.path.join(out, "report.html"), doc)


def main():
    if len(sys.argv) != 3:
        fail("usage: report.py OUT/data/index.json OUT")
    index = read_json(sys.argv[1])
    out = sys.argv[2]
    packings = index.get("packings", [])
    if not packings:
        fail("%s: no packings" % sys.argv[1])
    for pk in packings:
        if "dem_json" in pk:  # a `jampack dem --protocol paper` run: frictional, uniaxial
            pk["dem"] = read_json(pk["dem_json"])
            pk["sweep"] = None
            for st in pk.get("states", []):
                st["dem"] = True
        else:
            pk["sweep"] = read_json(pk["sweep_json"])
        pk["sweep_dir"] = index.get("sweep_dir", "")
        if not pk.get("states"):
            fail("%s: no analysed states" % pk["name"])
    fig1(packings, out)
    fig2(packings[0], out)
    fig3(packings[0], out)
    fig4(packings[0], out)
    lines, _ = report_md(packings, out)
    report_html(lines, out)


if __name__ == "__main__":
    main()
