"""The result of an update: correlation before and after, the changed variables, what the test pins, re-predictions.

It keeps the result contract (:mod:`suv_mj.util.results`): ``to_dict()`` (the ``--json`` keys first),
``table()``, ``plot(ax=None)`` (the test's against the model's frequencies, before and after), ``plot_mac()``
(the MAC matrices, tests with shapes), ``save(folder)`` (the run folder's files, see :meth:`UpdateResult.save`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..util.numbers import fixed, signed, significant
from .correlate import Correlation
from .update_fit import UpdateFit
from .measured_modes import ModalTest
from .predictions import NULL_DB, DesignPrediction

__all__ = ["UpdateResult", "unit_of"]


def unit_of(key: str) -> str:
    """The SI unit of a variable by its key (masses, stiffnesses and dampings)."""
    if key.endswith(".mass"):
        return "kg"
    hinge = key.startswith(("floor_joints.", "joints."))
    if key.endswith("stiffness"):
        return "N*m/rad" if hinge else "N/m"
    return "N*m*s/rad" if hinge else "N*s/m"


def _pct(x) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{fixed(x, 2)} %"


def _mac(x) -> str:
    return "" if x is None else fixed(x, 3)


@dataclass(frozen=True, eq=False)
class UpdateResult:
    """What :func:`suv_mj.calibration.update.update` found.

    Attributes
    ----------
    test : ModalTest
    fit : UpdateFit
    before, after : Correlation
        The test against the model before and after the update.
    prediction_before, prediction_after : DesignPrediction or None
        None where the update was run without predictions.
    model_text : str
        The updated model file.
    model : Model
        The updated model.
    prior_source : str
        The model file the update started from.
    has_paper_design : bool
        Whether a design (the paper's optimum) was given to re-predict.
    setup : tuple of str
        Variables of the test's set-up: fitted (``fit``, the correlation after), left at their prior in
        ``model``, ``model_text`` and ``prediction_after`` (the vehicle in service).
    verdict : Verdict
        Explained or not, what is left, the parameters that could explain it, the design consequences
        (:mod:`suv_mj.calibration.update_verdict`).
    """

    test: ModalTest
    fit: UpdateFit
    before: Correlation
    after: Correlation
    prediction_before: DesignPrediction | None
    prediction_after: DesignPrediction | None
    model_text: str
    model: object
    prior_source: str
    has_paper_design: bool = False
    setup: tuple = ()
    verdict: object = None

    @property
    def model_file_name(self) -> str:
        """The updated model file's name in the run folder: ``<model stem>_updated.toml``."""
        stem = Path(self.prior_source).stem if self.prior_source and not self.prior_source.startswith("<") else "model"
        return f"{stem}_updated.toml"

    def variables(self) -> dict:
        f = self.fit
        out = {}
        interval = f.interval
        for i, k in enumerate(f.keys):
            # An uncertainty wider than the variable's whole log range is the prior's, not the test's: None.
            sig = float(f.sigma[i])
            wide = sig > math.log(f.upper[i] / f.lower[i])
            pct = None if wide else 100 * math.expm1(sig)
            out[k] = {"prior": float(f.prior[i]), "updated": float(f.values[i]), "ratio": float(f.ratios[i]),
                      "uncertainty_percent": pct,
                      "interval_95": None if wide else [float(interval[i, 0]), float(interval[i, 1])],
                      "identifiability": f.labels[i], "lower_ratio": float(f.lower[i]),
                      "upper_ratio": float(f.upper[i]), "on_bound": k in f.on_bound, "unit": unit_of(k),
                      "setup": k in self.setup}
        return out

    def headline(self) -> dict:
        """The ``--json`` keys: ``test``, ``kind``, ``test_modes``, ``variables``, ``before``, ``after``,
        ``singular_values``, ``pinned``, ``free``, ``pinned_combinations``, ``seat_level_db``,
        ``paper_optimum_delta_db``, ``optimum_db``, ``optimum_delta_db`` (each ``{before, after}``), ``setup``,
        ``evaluations``, ``rounds``, ``converged``, ``cost`` (NaN written as None)."""
        keep = ("verdict", "test", "kind", "frequency", "test_modes", "variables", "before", "after",
                "singular_values", "pinned", "weakly_identified", "free", "pinned_combinations", "seat_level_db",
                "paper_optimum_delta_db", "optimum_db", "optimum_delta_db", "setup", "evaluations", "rounds",
                "converged", "cost", "residual_scale", "interval_quantile")
        d = self.to_dict()
        return {k: d[k] for k in keep}

    def to_dict(self) -> dict:
        """:meth:`headline`'s keys, then ``pairs`` and ``unpaired_model`` (each ``{before, after}``) and ``notes``."""
        return _finite(self._dict())

    def _dict(self) -> dict:
        f = self.fit
        pb, pa = (p.to_dict() if p is not None else dict.fromkeys(("seat_level_db", "paper_optimum_delta_db",
                  "optimum_db", "optimum_delta_db")) for p in (self.prediction_before, self.prediction_after))
        return {
            "verdict": self.verdict.to_dict() if self.verdict is not None else None,
            "test": self.test.source, "kind": self.test.kind, "frequency": self.test.frequency,
            "test_modes": len(self.test.modes),
            "variables": self.variables(),
            "before": self.before.summary(), "after": self.after.summary(),
            "singular_values": [float(s) for s in f.singular_values],
            "pinned": list(f.pinned), "weakly_identified": list(f.weak), "free": list(f.free),
            "pinned_combinations": [self.fit.combination_text(i) for i, s in enumerate(f.singular_values) if s > 1],
            **{k: {"before": pb[k], "after": pa[k]} for k in ("seat_level_db", "paper_optimum_delta_db",
                                                                 "optimum_db", "optimum_delta_db")},
            "setup": list(self.setup),
            "evaluations": f.evaluations, "rounds": f.rounds, "converged": f.converged, "cost": f.cost,
            "residual_scale": f.residual_scale, "interval_quantile": f.quantile,
            "pairs": {"before": [p.to_dict() for p in self.before.pairs],
                      "after": [p.to_dict() for p in self.after.pairs]},
            "unpaired_model": {"before": list(self.before.unpaired_model), "after": list(self.after.unpaired_model)},
            "notes": list(self.test.notes),
        }

    # ------------------------------------------------------------------------------------------ text
    def correlation_rows(self) -> list[dict]:
        """One row per test mode: its pair before and after (model id, Hz, error, MAC), blank where unpaired."""
        rows = []
        b = {p.index: p for p in self.before.pairs}
        a = {p.index: p for p in self.after.pairs}
        for i, t in enumerate(self.test.modes):
            row = {"test_mode": t.name, "test_frequency_hz": t.frequency_hz}
            for tag, p in (("before", b.get(i)), ("after", a.get(i))):
                row.update({f"{tag}_model_id": p.model_id if p else "",
                            f"{tag}_model_frequency_hz": p.model_frequency_hz if p else None,
                            f"{tag}_frequency_error_percent": 100 * p.frequency_error if p else None,
                            f"{tag}_mac": p.mac if p else None})
            rows.append(row)
        return rows

    def correlation_table(self, minus: str = "-") -> str:
        """The correlation before and after, as markdown (``minus``: the minus sign, U+2212 in a report)."""
        head = ("| test mode | test (Hz) | model mode before | before (Hz) | error | MAC | model mode after | after (Hz) "
                "| error | MAC |\n|---|---:|---|---:|---:|---:|---|---:|---:|---:|")
        lines = [head]
        for r in self.correlation_rows():
            cells = [r["test_mode"], fixed(r["test_frequency_hz"], 2)]
            for tag in ("before", "after"):
                hz = r[f"{tag}_model_frequency_hz"]
                err = r[f"{tag}_frequency_error_percent"]
                cells += [f"`{r[f'{tag}_model_id']}`" if r[f"{tag}_model_id"] else "unpaired",
                          "" if hz is None else fixed(hz, 2), "" if err is None else signed(err, 1, minus) + " %",
                          _mac(r[f"{tag}_mac"])]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def variables_table(self) -> str:
        """The variables: prior, updated, ratio, one-sigma uncertainty, bounds, as markdown."""
        lines = ["| variable | prior | updated | ratio | uncertainty (1σ) | 95 % interval (ratio) | what the test says "
                 "| bounds (ratio) |", "|---|---:|---:|---:|---:|---|---|---|"]
        for k, v in self.variables().items():
            name = f"`{k}` (test set-up)" if v["setup"] else f"`{k}`"
            pct = v["uncertainty_percent"]
            sigma = "wider than its range" if pct is None else \
                f"±{fixed(pct, 0) if pct >= 10 else significant(pct, 2)} %"
            iv = v["interval_95"]
            interval = "" if iv is None else f"{fixed(iv[0], 3)}–{fixed(iv[1], 3)}"
            label = v["identifiability"] + (" (held at its prior)" if v["identifiability"] == "not identified" else "")
            lines.append(f"| {name} | {significant(v['prior'])} {v['unit']} | {significant(v['updated'])} {v['unit']} | "
                         f"{fixed(v['ratio'], 3)} | {sigma} | {interval} | {label} | "
                         f"{significant(v['lower_ratio'], 3)}–{significant(v['upper_ratio'], 3)} |")
        if self.setup:
            lines.append("")
            lines.append(f"Test set-up ({', '.join(self.setup)}): fitted to the test, then left at the prior in the "
                         "updated model file and in the design quantities after the update (the vehicle in service).")
        return "\n".join(lines)

    def identifiability_text(self, minus: str = "-") -> str:
        """The singular values, the combinations the test pins, the pinned and free variables, the residual scale."""
        f = self.fit
        sv = ", ".join(significant(s, 3) for s in f.singular_values)
        strong = [i for i, s in enumerate(f.singular_values) if s > 1]
        lines = [f"Singular values of the Jacobian of the test's residuals (tolerance units, per whole log range of "
                 f"each variable): {sv}; {len(strong)} of {len(f.keys)} combinations are pinned by the test "
                 "(value > 1)."]
        for i in strong:
            lines.append(f"- {significant(f.singular_values[i], 3)}: {f.combination_text(i, minus=minus)}")
        from .update_fit import IDENTIFIED_SHARE, WEAK_SHARE

        bound = [k for k in f.keys if k in f.on_bound]
        lines.append(f"Identified (1σ at most {100 * IDENTIFIED_SHARE:g} % of the log range): {', '.join(f.pinned) or 'none'}. "
                     f"Weakly identified (at most {100 * WEAK_SHARE:g} %): {', '.join(f.weak) or 'none'}. "
                     f"Not identified, held at the prior and written unchanged: {', '.join(f.free) or 'none'}. "
                     f"Driven to a bound: {', '.join(bound) or 'none'}.")
        lines.append(f"Uncertainty: the residual-scaled Gauss–Newton covariance s²(JᵀJ)⁻¹, s = "
                     f"{significant(f.residual_scale, 3)} (1: the residuals within their stated uncertainties; above "
                     f"1, a misfit the variables cannot remove widens them); 95 % intervals ±{fixed(f.quantile, 2)} σ.")
        return "\n".join(lines)

    def predictions_table(self, minus: str = "-") -> str:
        """The design quantities before and after, as markdown."""
        pb, pa = self.prediction_before, self.prediction_after
        if pb is None or pa is None:
            return "Design quantities: not re-predicted."
        null = f"a null (below {NULL_DB:g} dB)"

        def change(x: float) -> str:
            return signed(x, 2, minus)

        def opt(p):
            if p.optimum_delta_db is None:
                return "not predicted (no design box)"
            return null if p.optimum_is_null else change(p.optimum_delta_db)

        rows = [("seat level at the idle frequency (dB)", pb.seat_level_db, pa.seat_level_db, fixed)]
        if self.has_paper_design:
            rows.append(("the paper's optimum (Table 4's ratios), change (dB)", pb.paper_optimum_delta_db,
                         pa.paper_optimum_delta_db, change))
        lines = ["| design quantity | before | after |", "|---|---:|---:|"]
        for label, b, a, fmt in rows:
            lines.append(f"| {label} | {fmt(b)} | {fmt(a)} |")
        lines.append(f"| our optimum (study optimize), change (dB) | {opt(pb)} | {opt(pa)} |")
        return "\n".join(lines)

    def table(self) -> str:
        f, t = self.fit, self.test
        status = "converged" if f.converged else "stopped at its budget"
        out = (self.verdict.lines() if self.verdict is not None else []) + [
            f"update against {t.source} ({t.kind}, {t.frequency} frequencies: {len(t.modes)} test modes, frequency "
            f"tolerance {significant(100 * t.frequency_tolerance, 3)} %): {len(f.keys)} variables, {f.rounds} rounds, "
            f"{f.evaluations} evaluations, {status}", ""]
        out += [f"note: {n}" for n in t.notes]
        for tag, c in (("before", self.before), ("after", self.after)):
            s = c.summary()
            mean = "" if s["mean_mac"] is None else f", mean MAC {fixed(s['mean_mac'], 3)}"
            unpaired = "; ".join(f"{n} ({c.reasons[n]})" if n in c.reasons else n for n in c.unpaired_test)
            out.append(f"{tag}: {s['pairs']} pairs, frequency error rms {_pct(s['frequency_error_rms_percent'])}, "
                       f"max {_pct(s['frequency_error_max_percent'])}{mean}; unpaired test modes: "
                       f"{unpaired or 'none'}; model modes in the band the test did not pair: "
                       f"{', '.join(c.unpaired_model) or 'none'}")
        out += ["", self.correlation_table(), "", self.variables_table(), "", self.identifiability_text(), "",
                self.predictions_table()]
        return "\n".join(out)

    # ------------------------------------------------------------------------------------------ figures
    def plot(self, ax=None):
        """The model's frequency against the test's for every pair, before (open) and after (filled)."""
        from ..util.figures import subplots

        fig, ax = subplots(ax, figsize=(6.0, 5.5))
        every = []
        for tag, c, style in (("before", self.before, dict(mfc="none", color="C0")),
                              ("after", self.after, dict(color="C3"))):
            x = [p.test_frequency_hz for p in c.pairs]
            y = [p.model_frequency_hz for p in c.pairs]
            every += x + y
            ax.plot(x, y, "o", ms=6, label=f"{tag} the update", **style)
        lo, hi = (min(every) / 1.3, max(every) * 1.3) if every else (1.0, 50.0)
        mid = math.sqrt(lo * hi)
        # Names below right of the points on the left half, above left on the right half (off the diagonal), each
        # half's names spread apart vertically (axes fractions of the log axes) so that neighbours never overlap.
        from ..analyses.plots import spread_labels

        def frac(f):
            return math.log(f / lo) / math.log(hi / lo)

        pairs = sorted(self.after.pairs, key=lambda p: p.test_frequency_hz)
        for right in (True, False):
            group = [p for p in pairs if (p.test_frequency_hz < mid) == right]
            ys = spread_labels([frac(p.model_frequency_hz) + (-0.05 if right else 0.05) for p in group], 0.035,
                               0.02, 0.97)
            for p, y in zip(group, ys):
                x = frac(p.test_frequency_hz) + (0.03 if right else -0.03)
                ax.annotate(p.model_id, (p.test_frequency_hz, p.model_frequency_hz), xytext=(x, y),
                            textcoords="axes fraction", fontsize=6, ha="left" if right else "right", va="center",
                            arrowprops={"arrowstyle": "-", "color": "0.6", "lw": 0.5, "shrinkA": 0, "shrinkB": 2})
        ax.plot([lo, hi], [lo, hi], color="0.5", lw=0.8, label="model = test")
        ax.set(xscale="log", yscale="log", xlim=(lo, hi), ylim=(lo, hi), xlabel="test frequency (Hz)",
               ylabel="model frequency (Hz, |λ|/2π)", title=f"test against model: {Path(self.test.source).name}"[:60])
        from matplotlib.ticker import ScalarFormatter

        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_formatter(ScalarFormatter())
        ax.legend(fontsize=7, loc="upper left")
        fig.tight_layout()
        return fig

    def plot_mac(self, ax=None):
        """The MAC matrix (test modes × model modes) before and after; one axes (after) when ``ax`` is given."""
        from ..util.figures import pyplot

        plt = pyplot()
        if ax is not None:
            fig, panels = ax.figure, [("after", self.after, ax)]
        else:
            fig, axes = plt.subplots(1, 2, figsize=(11, 5.2), layout="constrained")  # room for the ids below
            panels = [("before", self.before, axes[0]), ("after", self.after, axes[1])]
        for tag, c, a in panels:
            order = np.argsort(c.model_frequency_hz)
            im = a.imshow(c.mac[:, order], vmin=0, vmax=1, cmap="viridis", aspect="auto")
            a.set_yticks(range(len(c.test_names)), [n[:18] for n in c.test_names], fontsize=6)
            a.set_xticks(range(len(order)), [c.model_ids[j] for j in order], rotation=90, fontsize=6)
            a.set_title(f"MAC {tag} the update", fontsize=9)
        fig.colorbar(im, ax=[p[2] for p in panels], shrink=0.8)
        return fig

    def save(self, folder) -> Path:
        """Write into ``folder``: ``update.json``, ``update.txt``, ``correlation.csv``, ``variables.csv``,
        ``frequencies.png``, ``mac.png`` (a test with shapes) and ``<model stem>_updated.toml``."""
        from ..util.figures import save_figure
        from ..util.io import atomic_write_json, atomic_write_text, csv_text

        folder = Path(folder)
        atomic_write_json(folder / "update.json", self.to_dict())
        atomic_write_text(folder / "update.txt", self.table() + "\n")
        atomic_write_text(folder / "correlation.csv", csv_text(self.correlation_rows()))
        atomic_write_text(folder / "variables.csv", csv_text([{"key": k, **v} for k, v in self.variables().items()]))
        atomic_write_text(folder / self.model_file_name, self.model_text)
        save_figure(self.plot(), folder / "frequencies.png")
        if self.test.has_shapes:
            save_figure(self.plot_mac(), folder / "mac.png")
        return folder


def _finite(obj):
    """NaN and infinity → None (JSON has neither)."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
