#!/usr/bin/python3
"""Plots of `ehvalve-sim report --out DIR` (Figs. 6 and 9-13 of the paper, the three controllers
overlaid): reads DIR/report.json, DIR/traces, DIR/psd, DIR/bode and DIR/feedback.csv and writes
DIR/plots/*.png, one process per figure. Exits with 3 when matplotlib is missing."""
import json
import multiprocessing
import os
import sys

USAGE = "usage: plot_report.py DIR   (DIR written by `ehvalve-sim report --out DIR`; plots go to DIR/plots)"
if len(sys.argv) == 2 and sys.argv[1] in ("-h", "--help"):
    print(USAGE)
    print(__doc__)
    sys.exit(0)
if len(sys.argv) != 2:
    print(USAGE, file=sys.stderr)
    sys.exit(2)
if not os.path.isfile(os.path.join(sys.argv[1], "report.json")):
    print(f"plot_report.py: {sys.argv[1]} holds no report.json (run ehvalve-sim report --out DIR first)",
          file=sys.stderr)
    sys.exit(2)

try:
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError as missing:
    print(f"plot_report.py: {missing.name} is missing; install python3-numpy and python3-matplotlib "
          "(bash tools/install-deps.sh)", file=sys.stderr)
    sys.exit(3)

CONTROLLERS = ("analog", "tustin", "digital")
COLOURS = {"analog": "tab:blue", "tustin": "tab:orange", "digital": "tab:green"}
WINDOW_S = 0.1  # the metrics start after the first period of the 10 Hz references
SHAPES = (("square_50", "50 % square"), ("triangle_70", "70 % triangle"), ("sine_70", "70 % sine"))


class Report:
    def __init__(self, directory):
        self.directory = directory
        with open(os.path.join(directory, "report.json")) as f:
            rows = json.load(f)["rows"]
        self.rows = {(r["controller"], r["pressure_bar"], r["experiment"]): r for r in rows}
        self.pressures = sorted({r["pressure_bar"] for r in rows})  # 20 and 100, or --pressure-bar's
        self.traces = {}

    def path(self, *parts):
        return os.path.join(self.directory, *parts)

    def trace(self, controller, bar, experiment):
        """Columns t_s, r_m, x_m of a run."""
        key = (controller, bar, experiment)
        if key not in self.traces:
            data = np.loadtxt(self.path("traces", f"{controller}_{bar:g}bar_{experiment}.csv"),
                              delimiter=",", skiprows=1, usecols=(0, 1, 2))
            self.traces[key] = data[:, 0], data[:, 1], data[:, 2]
        return self.traces[key]

    def delay(self, controller, bar, experiment):
        return self.rows[(controller, bar, experiment)]["delay_s"] or 0.0

    def residual(self, controller, bar, experiment):
        """eq. 8: x(t) - r(t - tau_x) over the metrics' window, tau_x from report.json."""
        t, r, x = self.trace(controller, bar, experiment)
        keep = t >= WINDOW_S
        return t[keep], x[keep] - np.interp(t[keep] - self.delay(controller, bar, experiment), t, r)

    def sweep(self, controller, bar, name):
        with open(self.path("bode", f"{controller}_{bar:g}bar_{name}.json")) as f:
            b = json.load(f)
        p = [q for q in b["points"] if q["magnitude"] is not None]
        return (np.array([q["frequency_hz"] for q in p]), np.array([q["magnitude"] for q in p]),
                np.array([q["phase_deg"] for q in p]), b["delay_s"])

    def save(self, fig, name):
        # fixed margins in inches: tight_layout's text measurement on log axes costs more than drawing
        width, height = fig.get_size_inches()
        fig.subplots_adjust(left=0.85 / width, right=1 - 0.2 / width, bottom=0.6 / height, top=1 - 0.4 / height,
                            hspace=0.35, wspace=0.22)
        fig.savefig(self.path("plots", name), dpi=100)
        plt.close(fig)


def fig06(rep):
    fb = np.genfromtxt(rep.path("feedback.csv"), delimiter=",", names=True)
    fig, (mag, pha) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for c in CONTROLLERS:
        mag.loglog(fb["frequency_hz"], fb[f"{c}_magnitude_a_per_v"], color=COLOURS[c], label=c)
        pha.semilogx(fb["frequency_hz"], fb[f"{c}_phase_deg"], color=COLOURS[c], label=c)
    for a in (mag, pha):
        a.axvline(5e3, color="grey", ls=":", label="Nyquist 5 kHz")
        a.grid(True, which="both", alpha=0.3)
        a.legend()
    mag.set_title("Fig. 6: feedback K = -dI_ref/dV_m (measured position in V to I_ref), outer K_p slope")
    mag.set_ylabel("|K| [A/V]")
    pha.set_ylabel("phase of K [deg]")
    pha.set_xlabel("frequency [Hz]")
    rep.save(fig, "fig06_feedback.png")


def time_figure(rep, experiment, title, name):
    """Figs. 9 and 10: reference and position, and the residual eta_x, per pressure."""
    fig, axes = plt.subplots(2, len(rep.pressures), figsize=(13, 7.5), sharex=True, squeeze=False)
    for col, bar in enumerate(rep.pressures):
        top, bottom = axes[0, col], axes[1, col]
        t, r, _ = rep.trace(CONTROLLERS[0], bar, experiment)
        view = (t >= 0.1) & (t <= 0.3)
        top.plot(t[view], r[view] * 1e3, color="black", ls="--", label="reference r")
        for c in CONTROLLERS:
            t, _, x = rep.trace(c, bar, experiment)
            top.plot(t[view], x[view] * 1e3, color=COLOURS[c], label=f"x, {c}")
            te, eta = rep.residual(c, bar, experiment)
            sel = te <= 0.3
            bottom.plot(te[sel], eta[sel] * 1e6, color=COLOURS[c],
                        label=f"{c} (tau_x {rep.delay(c, bar, experiment) * 1e3:.2f} ms)")
        top.set_title(f"{title}, {bar} bar")
        top.set_ylabel("position [mm]")
        bottom.set_ylabel("residual eta_x = x - r(t - tau_x) [um]")
        bottom.set_xlabel("time [s]")
        for a in (top, bottom):
            a.grid(True, alpha=0.3)
            a.legend(fontsize=8, loc="upper right")
    rep.save(fig, name)


def coil(rep):
    """The current a coil must follow: I_ref, the coil current and the bridge voltage of the digital
    controller on the 70 % triangle at the lowest pressure of the report (the realistic inner loop;
    zero for the ideal one)."""
    bar = rep.pressures[0]
    data = np.loadtxt(rep.path("traces", f"digital_{bar:g}bar_triangle_70.csv"), delimiter=",",
                      skiprows=1, usecols=(0, 4, 5, 9))
    t, i_ref, i, u = data[:, 0], data[:, 1], data[:, 2], data[:, 3]
    view = (t >= 0.2) & (t <= 0.26)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(13, 7), sharex=True)
    top.plot(t[view], i_ref[view], color="tab:blue", lw=0.8, label="I_ref (with the 500 Hz dither)")
    top.plot(t[view], i[view], color="tab:red", lw=0.8, label="coil current")
    top.set_ylabel("current [A]")
    top.set_title(f"digital controller, 70 % triangle 10 Hz, {bar:g} bar: current and coil voltage")
    bottom.plot(t[view], u[view], color="tab:green", lw=0.8, label="bridge voltage (tick mean)")
    bottom.set_ylabel("voltage [V]")
    bottom.set_xlabel("time [s]")
    for a in (top, bottom):
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8, loc="upper right")
    rep.save(fig, "coil_triangle_70.png")


def fig09(rep):
    time_figure(rep, "square_50", "Fig. 9: 50 % square wave, 10 Hz", "fig09_square_50.png")


def fig10(rep):
    time_figure(rep, "triangle_70", "Fig. 10: 70 % triangle, 10 Hz", "fig10_triangle_70.png")


def fig11(rep):
    fig, axes = plt.subplots(1, len(rep.pressures), figsize=(13, 5), sharey=True, squeeze=False)
    for col, bar in enumerate(rep.pressures):
        a = axes[0, col]
        a.axhspan(-1, 1, color="grey", alpha=0.15, label="+-1 dB")
        for c in CONTROLLERS:
            for name, ls, stroke in (("sweep_5", "-", "5 %"), ("sweep_90", "--", "90 %")):
                f, m, _, _ = rep.sweep(c, bar, name)
                a.semilogx(f, 20 * np.log10(m), color=COLOURS[c], ls=ls, marker=".", label=f"{c}, {stroke}")
        a.axvline(100, color="grey", ls=":")
        a.set_title(f"Fig. 11: closed-loop |X/R|, 5 % and 90 % stroke, {bar} bar")
        a.set_xlabel("frequency [Hz]")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8, ncol=2, loc="lower left")
    axes[0, 0].set_ylabel("magnitude [dB]")
    rep.save(fig, "fig11_bode_magnitude.png")


def fig12(rep):
    fig, axes = plt.subplots(1, len(rep.pressures), figsize=(13, 5), sharey=True, squeeze=False)
    for col, bar in enumerate(rep.pressures):
        a = axes[0, col]
        for c in CONTROLLERS:
            f, _, phase, delay = rep.sweep(c, bar, "sweep_5")
            a.semilogx(f, phase, color=COLOURS[c], marker=".", label=c)
            if delay is not None:
                a.semilogx(f, -360 * f * delay, color=COLOURS[c], ls="-.", label=f"{c}: delay {delay * 1e3:.2f} ms")
        a.axvline(100, color="grey", ls=":")
        a.set_ylim(-450, 45)
        a.set_title(f"Fig. 12: 5 % closed-loop phase (dash-dot: pure delay), {bar} bar")
        a.set_xlabel("frequency [Hz]")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8, loc="lower left")
    axes[0, 0].set_ylabel("phase of X/R [deg]")
    rep.save(fig, "fig12_bode_phase_5.png")


def fig13(rep):
    fig, axes = plt.subplots(len(SHAPES), len(rep.pressures), figsize=(13, 9.5), sharex=True,
                             squeeze=False)
    for row, (experiment, label) in enumerate(SHAPES):
        for col, bar in enumerate(rep.pressures):
            a = axes[row, col]
            for c in CONTROLLERS:
                te, eta = rep.residual(c, bar, experiment)
                sel = te <= 0.4
                a.plot(te[sel], eta[sel] * 1e6, color=COLOURS[c], lw=0.8, label=c)
            a.set_title(f"Fig. 13: residual, {label} 10 Hz, {bar} bar", fontsize=10)
            a.set_ylabel("eta_x [um]")
            a.grid(True, alpha=0.3)
            a.legend(fontsize=8, loc="upper right")
    for a in axes[-1]:
        a.set_xlabel("time [s]")
    rep.save(fig, "fig13_residual.png")


def fig13_psd(rep):
    fig, axes = plt.subplots(len(SHAPES), len(rep.pressures), figsize=(13, 9.5), sharex=True,
                             sharey=True, squeeze=False)
    for row, (experiment, label) in enumerate(SHAPES):
        for col, bar in enumerate(rep.pressures):
            a = axes[row, col]
            for c in CONTROLLERS:
                f, psd = np.loadtxt(rep.path("psd", f"{c}_{bar:g}bar_{experiment}.csv"), delimiter=",",
                                    skiprows=1, usecols=(0, 1), unpack=True)
                keep = f > 0
                a.loglog(f[keep], np.sqrt(psd[keep]) * 1e6,
                         color=COLOURS[c], lw=0.8, label=c)
            a.axhline(0.04, color="black", ls=":", label="0.04 um/sqrt(Hz) (sensor noise)")
            a.set_title(f"Fig. 13: Welch PSD of eta_x, {label} 10 Hz, {bar} bar", fontsize=10)
            a.set_ylabel("sqrt(PSD) [um/sqrt(Hz)]")
            a.grid(True, which="both", alpha=0.3)
            a.legend(fontsize=7, loc="lower left")
    for a in axes[-1]:
        a.set_xlabel("frequency [Hz]")
    rep.save(fig, "fig13_residual_psd.png")


FIGURES = (fig13, fig13_psd, fig09, fig10, fig11, fig12, fig06, coil)  # the slowest first


def draw(job):
    directory, index = job
    FIGURES[index](Report(directory))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: plot_report.py DIR   (DIR written by ehvalve-sim report)", file=sys.stderr)
        sys.exit(2)
    os.makedirs(os.path.join(sys.argv[1], "plots"), exist_ok=True)
    with multiprocessing.Pool(min(len(FIGURES), os.cpu_count() or 1)) as pool:
        pool.map(draw, [(sys.argv[1], i) for i in range(len(FIGURES))], chunksize=1)
