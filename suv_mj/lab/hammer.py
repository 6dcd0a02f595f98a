"""A virtual hammer test in MuJoCo's time domain: force pulses, accelerations, H1 FRFs (pyFRF), LSCF modes (sdypy-EMA).

The paper validated its model with a vertical hammer test of the assembled vehicle (Table 3's experiment column).
Here the hammer is a half-sine force pulse of ``contact_s`` (default 3 ms: a rubber-tipped modal hammer on sheet
metal, flat spectrum to about 1/contact_s ≈ 300 Hz) applied through MuJoCo's ``xfrc_applied`` at a point and
direction (vertical by default) of one body, as a force at the body's mass centre plus its moment about it
(lever arm at rest). The model is stepped with RK4 at ``sample_rate`` from rest for ``duration_s`` per hit; each
step's generalised accelerations give every measurement point's acceleration through its rest point Jacobian
(:func:`suv_mj.dynamics.kinematics.point_jacobian`; the model is linear about rest). Each hit has its own force level (±20 %)
and independent white measurement noise on the force and every channel (``noise`` times the channel's RMS).

FRFs: pyFRF's H1 estimator (cross spectrum over the force's auto spectrum), averaged linearly over the hits,
rectangular window on force and response: the record is long enough that every mode has decayed within it
(the slowest, the floor bounce at about 1 Hz with 17 % damping, to under 1 % of its start), so no exponential
window is needed and the identified damping is not biased by one.

Modes: sdypy-EMA's LSCF on all channels together (one common denominator), band by band; in each band one pole per
linear pole frequency, excited or not (a headless pick in place of the stability chart's; the chart is sdypy's, as
its ``select_closest_poles`` computes it), then the modal constants by LSFD with the poles of every band and lower
and upper residuals, and each identified mode matched by MAC to the model's linear modes. Every pole goes into
LSFD because a pole left out, however weakly excited, puts its response onto its neighbours' constants (on the
paper's model the heavily damped floor pitch, ζ 0.27, next to the floor roll). The bands come from the model's own
modes (:func:`identification_bands`): from a third of the lowest natural frequency to 15 % above the highest (an
edge just below a mode biases LSCF's poles of the modes under it), split at the widest gap between consecutive
modes where they lie at least a factor 2 apart (the body on its springs below it, fitted as accelerance; above it
as receptance), each edge a round number; on the paper's model 0.3-4 Hz and 4-50 Hz. A test identifies the damped
system's poles, so its frequency is compared with |λ|/2π of the linear system's damped eigenvalue (the undamped
frequency of eq. 26 is listed beside it). A mode the hammer point barely excites (its share of the response at its
own frequency below ``excitation_threshold``) is reported as not excited instead of being forced out of the noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..dynamics import linear, mjcf
from ..analyses import modeid
from ..analyses.reference import ReferenceColumn
from . import uff
from ..model import Model, ModelError
from ..analyses.points import Point
from ..util.numbers import fixed, signed

#: Contact times a modal hammer has (s), both ends included: a steel tip (0.5 ms) to a soft rubber tip (50 ms).
CONTACT_RANGE_S = (0.5e-3, 50e-3)
#: Seeds of the force levels and the noise: the bounds of ``study --seed`` (numpy takes any integer of 0 or above).
SEED_RANGE = (0, 2**32 - 1)

__all__ = ["CONTACT_RANGE_S", "SEED_RANGE", "HammerMode", "HammerSettings", "HammerTest", "Identification",
           "hammer_test", "identification_bands", "identify", "pulse"]


@dataclass(frozen=True)
class HammerSettings:
    """How the virtual test is run (SI).

    ``contact_s`` pulse length (half-sine), ``peak_force_n``, ``sample_rate`` (Hz, also MuJoCo's step),
    ``duration_s`` per hit, ``hits`` averaged, ``noise`` relative RMS measurement noise, ``seed``,
    ``band_hz`` (low, high) shown, identified and written to UFF, ``bands_hz`` the LSCF bands (low Hz, high Hz,
    polynomial order, FRF form fitted) — both None: from the model's modes (:func:`identification_bands`) —,
    ``max_order`` a cap on the order, ``stability`` (frequency, damping) tolerances of
    sdypy's stability chart, ``zero_padding`` factor of the FFT, ``excitation_threshold`` share below which a
    mode is not excited (its pole is still fitted, but it is not reported as identified).
    """

    contact_s: float = 3e-3
    peak_force_n: float = 200.0
    sample_rate: float = 2000.0
    duration_s: float = 8.0
    hits: int = 4
    noise: float = 0.005
    seed: int = 0
    band_hz: tuple | None = None
    bands_hz: tuple | None = None
    stability: tuple = (0.002, 0.1)
    zero_padding: int = 4
    max_order: int = 40
    excitation_threshold: float = 0.2

    def check(self) -> None:
        """Refuse settings the test cannot run with (ModelError, one line)."""
        lo, hi = CONTACT_RANGE_S
        ms = self.contact_s * 1e3
        # Both ends belong to the range; a value given in ms and divided by 1000 may round just past one of them.
        if not (math.isfinite(ms) and lo * 1e3 * (1 - 1e-12) <= ms <= hi * 1e3 * (1 + 1e-12)):
            raise ModelError(f"--contact {ms:g} ms: choose {lo * 1e3:g}-{hi * 1e3:g} ms")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or \
                not SEED_RANGE[0] <= self.seed <= SEED_RANGE[1]:
            raise ModelError(f"--seed {self.seed}: choose a seed between {SEED_RANGE[0]} and {SEED_RANGE[1]}")
        if not 1 <= self.hits <= 100:
            raise ModelError(f"--hits {self.hits}: choose 1-100")
        if not (math.isfinite(self.noise) and 0 <= self.noise < 1):
            raise ModelError(f"--noise {self.noise}: choose 0 <= noise < 1 (relative RMS)")
        if not 1.0 <= self.duration_s <= 120.0:
            raise ModelError(f"--duration {self.duration_s}: choose 1-120 s")


def pulse(settings: HammerSettings) -> np.ndarray:
    """Force samples (N) of one hit: a half-sine of ``contact_s`` at the start of the record, zero after.

    Each sample is the pulse's mean over its sample interval, the force MuJoCo holds over that step: every
    step delivers exactly the impulse of the continuous pulse in it, so a contact shorter than a sample (0.5 ms at
    2 kHz) still delivers its whole impulse 2·F·T/π, and the response and the force record see the same held force.
    """
    n = int(round(settings.duration_s * settings.sample_rate))
    dt = 1.0 / settings.sample_rate
    T = settings.contact_s
    a = np.clip(np.arange(n) * dt, 0.0, T)
    b = np.clip((np.arange(n) + 1) * dt, 0.0, T)
    # ∫_a^b sin(πt/T) dt = T/π (cos(πa/T) − cos(πb/T)), divided by the interval dt
    return settings.peak_force_n * T / np.pi * (np.cos(np.pi * a / T) - np.cos(np.pi * b / T)) / dt


@dataclass(frozen=True)
class HammerMode:
    """One model mode and what the test made of it (frequencies Hz, damping ratios, MAC; None where not found)."""

    id: str
    model_frequency_hz: float
    model_pole_frequency_hz: float
    model_damping_ratio: float
    excitation: float
    excited: bool
    frequency_hz: float | None
    damping_ratio: float | None
    matched_id: str | None
    mac: float | None
    reference_hz: float | None = None
    outside_band: bool = False

    @property
    def identified(self) -> bool:
        return self.frequency_hz is not None

    @property
    def frequency_error_percent(self) -> float | None:
        if self.frequency_hz is None:
            return None
        return 100 * (self.frequency_hz / self.model_pole_frequency_hz - 1)

    def to_dict(self) -> dict:
        return {"id": self.id, "frequency_hz": self.frequency_hz, "damping_ratio": self.damping_ratio,
                "matched_id": self.matched_id, "model_frequency_hz": self.model_frequency_hz,
                "model_pole_frequency_hz": self.model_pole_frequency_hz, "model_damping_ratio": self.model_damping_ratio,
                "mac": self.mac, "frequency_error_percent": self.frequency_error_percent,
                "excitation_share": self.excitation, "excited": self.excited,
                "status": self.status, "meets_acceptance": self.meets_acceptance}

    @property
    def meets_acceptance(self) -> bool:
        """Identified within 1 % of the linear pole frequency, matched to its own model mode with MAC ≥ 0.9."""
        return (self.frequency_hz is not None and abs(self.frequency_error_percent) <= 1.0
                and self.matched_id == self.id and self.mac >= 0.9)

    @property
    def status(self) -> str:
        if not self.excited:
            return "not excited at the hammer point"
        if self.frequency_hz is None:
            return "excited, outside the identification band" if self.outside_band else "excited, not identified"
        if self.meets_acceptance:
            return "identified"
        if abs(self.frequency_error_percent) > 1.0:
            return "identified, frequency off by more than 1 %"
        return "identified, MAC below 0.9" if self.matched_id == self.id else f"identified, MAC-matched to {self.matched_id}"


@dataclass(frozen=True, eq=False)
class HammerTest:
    """The virtual test: settings, the hit, channels, H1 FRFs, the stability data and the mode table."""

    settings: HammerSettings
    point: Point
    nodes: tuple
    channels: tuple  # (node number, direction code) per FRF row
    frequency_hz: np.ndarray
    frf: np.ndarray  # (channels, frequencies) accelerance (m/s²)/N
    coherence: np.ndarray
    force: np.ndarray  # first hit's force (N)
    modes: tuple
    poles: tuple  # (order, frequency Hz, damping) of the stable poles for the chart
    wall_s: float
    reference: ReferenceColumn | None = None  # a test's frequencies beside the modes (the paper's Table 3 experiment)

    def to_dict(self) -> dict:
        s = self.settings
        return {"point": self.point.to_dict(),
                "settings": {"contact_s": s.contact_s, "pulse": "half-sine", "peak_force_n": s.peak_force_n,
                             "sample_rate_hz": s.sample_rate, "duration_s": s.duration_s, "hits": s.hits,
                             "noise_relative_rms": s.noise, "seed": s.seed, "window": "rectangular (none)",
                             "averaging": f"linear over {s.hits} hits", "estimator": "H1 (pyFRF)",
                             "identification": "LSCF per band + LSFD with the poles of every band (sdypy-EMA)", "band_hz": list(s.band_hz),
                             "max_order": s.max_order, "excitation_threshold": s.excitation_threshold},
                "channels": len(self.channels),
                "modes": [{**m.to_dict(), **({self.reference.key: m.reference_hz} if self.reference else {})}
                          for m in self.modes],
                "identified": sum(m.identified for m in self.modes),
                "meeting_acceptance": [m.id for m in self.modes if m.meets_acceptance],
                "excited_below_35_hz": [m.id for m in self.modes if m.excited and m.model_pole_frequency_hz < 35],
                "not_excited": [m.id for m in self.modes if not m.excited], "wall_s": self.wall_s}

    def table(self) -> str:
        ref = self.reference
        lines = [f"hammer at {self.point.label} ({self.settings.contact_s * 1e3:g} ms half-sine, "
                 f"{self.settings.hits} hits, {len(self.channels)} channels, H1, LSCF)",
                 f"{'mode':20s} {'test Hz':>8s} {'model Hz':>8s} {'diff %':>7s} {'zeta test':>9s} {'zeta model':>10s} "
                 f"{'MAC':>6s} {'matched':20s} " + (f"{ref.title:>9s}  " if ref else "") + "status"]
        def num(x, width: int, digits: int, sign: bool = False) -> str:
            text = "" if x is None else signed(x, digits) if sign else fixed(x, digits)
            return f"{text:>{width}s}"

        for m in self.modes:
            lines.append(f"{m.id:20s} {num(m.frequency_hz, 8, 3)} {num(m.model_pole_frequency_hz, 8, 3)} "
                         f"{num(m.frequency_error_percent, 7, 2, True)} {num(m.damping_ratio, 9, 4)} "
                         f"{num(m.model_damping_ratio, 10, 4)} {num(m.mac, 6, 3)} {(m.matched_id or ''):20s} "
                         + (f"{m.reference_hz if m.reference_hz is not None else '':>9}  " if ref else "") + m.status)
        lines.append("model Hz: |λ|/2π of the damped linear system's pole (what a test identifies)"
                     + (f"; {ref.title}: {ref.source}" if ref else ""))
        return "\n".join(lines)

    def plot(self, ax=None):
        """FRFs (every channel, grey; the driving point black) with the identified modes named above them, and the
        stability chart below; into ``ax``: the FRFs only."""
        from ..analyses.plots import mark_modes
        from ..util.figures import pyplot, subplots

        own = ax is None
        if own:
            fig = pyplot().figure(figsize=(9.5, 8.2), layout="constrained")
            gs = fig.add_gridspec(3, 1, height_ratios=[1.4, 3, 2])
            ax = fig.add_subplot(gs[1])
            st = fig.add_subplot(gs[2], sharex=ax)
        else:
            fig, ax = subplots(ax)
            st = None
        f = self.frequency_hz
        band = (f >= self.settings.band_hz[0]) & (f <= self.settings.band_hz[1])
        for k, row in enumerate(self.frf):
            ax.semilogy(f[band], np.abs(row[band]), color="0.75", lw=0.5, label="other channels" if k == 1 else None)
        ax.semilogy(f[band], np.abs(self.frf[0][band]), color="k", lw=1.0, label="driving point")
        ax.set_xlim(f[band][0], f[band][-1])
        identified = [(m.id, m.frequency_hz) for m in self.modes if m.frequency_hz is not None]
        ax.set(ylabel="|accelerance| (m/s² per N)")
        title = f"virtual hammer test at {self.point.label}: H1 FRFs, identified modes (LSCF) named"
        if own:
            strip = fig.add_subplot(gs[0], sharex=ax)
            mark_modes(ax, strip, identified)
            strip.set_title(title, fontsize=10)
        else:
            for _, fr in identified:
                ax.axvline(fr, color="C3", lw=0.8, ls="--")
            ax.set_title(title, fontsize=10)
        if st is None:
            ax.set_xlabel("frequency (Hz)")
            ax.legend(fontsize=7)
        else:
            if self.poles:
                o, pf, _ = np.array(self.poles).T
                st.plot(pf, o, "o", ms=2, color="C0", label="stable poles")
            for n, (_, fr) in enumerate(identified):
                st.axvline(fr, color="0.55", ls=":", lw=0.8, label="identified modes" if n == 0 else None)
            st.set(xlabel="frequency (Hz)", ylabel="model order")
            st.set_title("stability chart (LSCF)", fontsize=10)
            fig.legend(*[sum(x, []) for x in zip(ax.get_legend_handles_labels(), st.get_legend_handles_labels())],
                       loc="outside right upper", fontsize=8)
        return fig

    def frf_csv(self) -> str:
        """``hammer_frf.csv``: frequency (to the identification band's top), then magnitude and phase of every
        channel."""
        f = self.frequency_hz
        keep = f <= self.settings.band_hz[1]
        cols = [f[keep]] + [x for h in self.frf for x in (np.abs(h[keep]), np.degrees(np.angle(h[keep])))]
        head = "frequency_hz," + ",".join(f"n{n}d{d}_abs_m_s2_per_N,n{n}d{d}_phase_deg" for n, d in self.channels)
        from ..util.io import csv_lines

        return head + "\n" + csv_lines(np.column_stack(cols), 7) + "\n"

    def save(self, folder) -> "Path":
        """Write ``hammer.json``, ``hammer.txt``, ``hammer.png`` and ``hammer_frf.csv`` into ``folder`` (a path or
        a run folder; :func:`suv_mj.util.results.save_result`), each atomically. Returns the folder."""
        from ..util.results import save_result

        return save_result(self, folder, "hammer", {"hammer_frf.csv": self.frf_csv()}, dpi=110)

    def uff_sets(self) -> list[dict]:
        """Geometry (15) and the H1 FRFs (58, per N at the hammer node along its direction)."""
        sets = [uff.geometry_set(self.nodes)]
        ref = (self.nodes[-1].number, uff.direction_code(self.point.direction))
        keep = self.frequency_hz <= self.settings.band_hz[1]  # above it the response is below the measurement noise
        for (num, d), h in zip(self.channels, self.frf):
            sets.append(uff.frf_set(f"hammer {num}:{d}", self.frequency_hz[keep], h[keep], (num, d), ref,
                                    ref_unit="N", note="H1"))
        return sets


def _excitation(sys: linear.LinearSystem, md: linear.Modes, b: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per model mode: (share of the response at its own pole frequency, |λ|/2π of its pole).

    The damped system's eigenvectors are given to the undamped mode they resemble (as
    :meth:`suv_mj.dynamics.linear.LinearSystem.modal_contributions`); share = Σ_ch |H_k|² / Σ_ch |H|² at that mode's frequency.
    """
    lam = sys.modal.poles
    owner = sys.pole_owners(md)
    share, pole_hz = np.zeros(len(md.frequency_hz)), np.zeros(len(md.frequency_hz))
    for k in range(len(md.frequency_hz)):
        mine = np.flatnonzero(owner == k)
        up = mine[np.argmax(lam[mine].imag)] if len(mine) else None
        pole_hz[k] = abs(lam[up]) / (2 * math.pi) if up is not None else md.frequency_hz[k]
        s = 2j * math.pi * (abs(lam[up].imag) / (2 * math.pi) if up is not None else md.frequency_hz[k])
        terms = sys.modal_terms(s, outputs=C, inputs=b)[:, 0, :]  # displacement per pole at the channels
        total = np.abs(terms.sum(axis=1)) ** 2
        part = np.abs(terms[:, mine].sum(axis=1)) ** 2
        share[k] = float(part.sum() / total.sum()) if total.sum() > 0 else 0.0
    return share, pole_hz


def _simulate(model: Model, point: Point, settings: HammerSettings, J: np.ndarray, rng) -> tuple[np.ndarray, np.ndarray]:
    """(forces (hits, n) N, accelerations (hits, channels, n) m/s²) with noise, from MuJoCo at RK4."""
    import mujoco

    mjm = mjcf.compile_model(model)
    mjm.opt.timestep = 1.0 / settings.sample_rate
    mjm.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    data = mujoco.MjData(mjm)
    bid = mjm.body(point.body).id
    lever = point.position - model.bodies[point.body].com
    shape = pulse(settings)
    n = len(shape)
    hits_f, hits_a = [], []
    from mujoco import rollout as _rollout

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    for _ in range(settings.hits):
        level = 1.0 + 0.2 * (2 * rng.random() - 1)
        force = level * shape
        mujoco.mj_resetData(mjm, data)
        qvel = np.zeros((n + 1, mjm.nv))
        steps = int(np.flatnonzero(force)[-1]) + 1
        for k in range(steps):  # the contact: force and moment about the mass centre on the body, step by step
            F = force[k] * point.direction
            data.xfrc_applied[bid, :3] = F
            data.xfrc_applied[bid, 3:] = np.cross(lever, F)
            mujoco.mj_step(mjm, data)
            qvel[k + 1] = data.qvel
        data.xfrc_applied[bid] = 0.0
        state = np.empty(mujoco.mj_stateSize(mjm, spec))
        mujoco.mj_getState(mjm, data, state, spec)
        states, _ = _rollout.rollout(mjm, mujoco.MjData(mjm), state[None, :], np.zeros((1, n - steps, mjm.nu)))
        qvel[steps + 1:] = states[0][:, 1 + mjm.nq:1 + mjm.nq + mjm.nv]
        # Each step's mean acceleration, (v_{k+1} − v_k)/dt: over the step the force is held at f_k, so mean
        # response and held force carry the same hold filter and H1 sees the system itself (to sinc² < 0.1 %).
        qacc = np.diff(qvel, axis=0) * settings.sample_rate
        if mjm.nv > J.shape[1]:  # a realised mount's internal nodes sit among the coordinates
            qacc = qacc[:, mjcf.coordinate_columns(mjm, model)]
        a = np.einsum("cj,nj->cn", J, qacc)
        if not np.all(np.isfinite(a)):
            from ..dynamics.simulate import DivergedError

            raise DivergedError("the hammer run diverged: lower --contact or raise the sample rate")
        hits_f.append(force + settings.noise * np.std(force) * rng.standard_normal(n))
        hits_a.append(a + settings.noise * a.std(axis=1, keepdims=True) * rng.standard_normal(a.shape))
    return np.array(hits_f), np.array(hits_a)


def hammer_test(model: Model, point: Point, settings: HammerSettings | None = None,
                sys: linear.LinearSystem | None = None, reference: ReferenceColumn | None = None) -> HammerTest:
    """Run the virtual hammer test at ``point`` and identify the modes.

    Parameters
    ----------
    model : Model
        The model; its measurement points (every body's, and the seat) are the channels, x, y and z each.
    point : Point
        Where and in which direction the hammer hits (:func:`suv_mj.analyses.points.parse_point`).
    settings : HammerSettings, optional
        Pulse, sampling, hits, noise, identification band (defaults as in the class).
    sys : LinearSystem, optional
        :func:`suv_mj.dynamics.linear.linearize` of ``model``, for the Jacobians and the linear modes it is matched to.
    reference : ReferenceColumn, optional
        A test's frequencies by mode id to print beside the modes (the command gives the paper's Table 3
        experiment column for the paper's vehicle).
    """
    import time

    import pyFRF

    from ..dynamics.kinematics import point_jacobian

    settings = settings or HammerSettings()
    settings.check()
    t0 = time.perf_counter()
    sys = linear.linearize(model) if sys is None else sys
    md = linear.modes(sys)
    ids = modeid.identify(model, sys, md)
    settings = identification_bands(settings, md.frequency_hz)
    hit_node = uff.Node(uff.HAMMER_NODE, point.body, point.position, f"hammer {point.label}")
    nodes = tuple(uff.nodes(model)) + (hit_node,)
    meas = [nd for nd in nodes if not nd.label.endswith("mass centre") and nd is not hit_node]
    # Channel 0: the driving point along the hammer's direction; then x, y, z at every measurement point.
    rows = [point.direction @ point_jacobian(model, point.body, point.position)]
    channels = [(hit_node.number, uff.direction_code(point.direction))]
    for nd in meas:
        Jp = point_jacobian(model, nd.body, nd.position)
        for k in range(3):
            rows.append(Jp[k])
            channels.append((nd.number, k + 1))
    J = np.array(rows)
    rng = np.random.default_rng(settings.seed)
    forces, accels = _simulate(model, point, settings, J, rng)
    # Zero-padded here, not through pyFRF's fft_len: pyFRF detrends each segment (scipy.signal.csd's
    # detrend='constant'), and the mean of a transient removed over the unpadded record leaks into every
    # interpolated line of a padded FFT; removed over the padded record it touches only 0 Hz.
    pad = (settings.zero_padding - 1) * forces.shape[1]
    forces_p = np.pad(forces, ((0, 0), (0, pad)))
    accels_p = np.pad(accels, ((0, 0), (0, 0), (0, pad)))
    # copy=False: the padded records are this function's own, and with no window pyFRF does not change them
    frf = pyFRF.FRF(sampling_freq=int(round(settings.sample_rate)), exc=forces_p[:, None, :], resp=accels_p,
                    exc_type="f", resp_type="a", window="none", frf_estimator="H1", copy=False)
    f = frf.get_f_axis()
    with np.errstate(all="ignore"):
        # pyFRF's get_FRF(frf_form="accelerance") and get_coherence() (one input: |H1 / H2|) from one H1: each of
        # them would compute it again from the spectra
        H1 = frf.get_H1()
        H = (H1 * np.power(1.j * frf.get_w_axis(), 2))[:, 0, :]
        coh = np.real(np.abs(H1[:, 0, :] / frf.get_H2()[:, 0, :])).reshape(len(channels), -1)
    # pyFRF converts to receptance and back: 0/0 at 0 Hz, where an accelerance is 0.
    H = np.where(np.isfinite(H), H, 0.0)
    coh = np.where(np.isfinite(coh), coh, 0.0)
    lo, hi = settings.band_hz
    ident = identify(f, H, sys, md, ids, rows[0], J, settings)
    share, pole_hz, excited, found, poles = ident.share, ident.pole_hz, ident.excited, ident.found, ident.poles
    order = np.argsort(md.frequency_hz)
    modes = []
    for k in order:
        fk = found.get(k)
        modes.append(HammerMode(ids[k], float(md.frequency_hz[k]), float(pole_hz[k]), float(md.damping_ratio[k]),
                                float(share[k]), bool(excited[k]), fk[0] if fk else None, fk[1] if fk else None,
                                fk[2] if fk else None, fk[3] if fk else None,
                                reference.get(ids[k]) if reference else None, not lo < pole_hz[k] < hi))
    return HammerTest(settings, point, nodes, tuple(channels), f, H, coh, forces[0], tuple(modes), tuple(poles),
                      time.perf_counter() - t0, reference)


def _round(x: float, how) -> float:
    """``x`` rounded by ``how`` (math.floor, math.ceil or round) to one significant digit: a band edge."""
    e = math.floor(math.log10(x))
    return float(how(x / 10.0**e) * 10.0**e) if e >= 0 else float(how(x * 10.0**-e) / 10.0**-e)


def identification_bands(settings: HammerSettings, frequency_hz) -> HammerSettings:
    """``settings`` with the identification band and the LSCF bands from the model's natural frequencies (Hz),
    where they are not given.

    The band runs from a third of the lowest frequency (rounded down to one significant digit; at least the
    frequency of two cycles per record, rounded up) to 15 % above the highest (rounded up; at most a quarter of the
    sample rate). It is split where two consecutive modes lie
    furthest apart, if at least a factor 2: at their geometric mean rounded to one digit (two where one would
    leave the gap); below the split the FRFs are fitted as accelerance (the body on its springs: dividing by ω²
    there magnifies the estimate's errors near 0 Hz), above it as receptance. Each band's polynomial order is four
    per mode in it, from 16 to ``max_order``. The paper's model gets 0.3-4 Hz (order 16) and 4-50 Hz (order 40).
    """
    from dataclasses import replace

    f = np.sort(np.asarray(frequency_hz, float))
    band = settings.band_hz
    if band is None:
        low = max(_round(f[0] / 3, math.floor), _round(2.0 / settings.duration_s, math.ceil))
        band = (low, min(_round(1.15 * f[-1], math.ceil), settings.sample_rate / 4))
    if settings.bands_hz is not None:
        return replace(settings, band_hz=tuple(band))
    inside = f[(f > band[0]) & (f < band[1])]
    edges = [band[0], band[1]]
    if len(inside) > 1:
        ratio = inside[1:] / inside[:-1]
        k = int(np.argmax(ratio))
        if ratio[k] >= 2.0:
            mean = math.sqrt(inside[k] * inside[k + 1])
            split = _round(mean, round)
            if not inside[k] < split < inside[k + 1]:
                split = float(f"{mean:.2g}")
            edges = [band[0], split, band[1]]
    bands = []
    for j, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        modes = int(np.sum((f >= lo) & (f < hi)))
        form = "accelerance" if j == 0 and len(edges) == 3 else "receptance"
        bands.append((lo, hi, int(min(settings.max_order, max(16, 4 * modes))), form))
    return replace(settings, band_hz=tuple(band), bands_hz=tuple(bands))


@dataclass(frozen=True, eq=False)
class Identification:
    """What LSCF and LSFD made of a set of FRFs, per model mode ``k`` (the index into ``md``).

    ``found`` {k: (Hz, damping ratio, id of the model mode of largest MAC, that MAC)} of the modes identified;
    ``shapes`` {k: complex modal constants at the channels} of the same modes; ``share``, ``pole_hz``, ``excited``
    per model mode (:func:`_excitation`); ``poles`` (order, Hz, damping) of the stability chart.
    """

    found: dict
    shapes: dict
    share: np.ndarray
    pole_hz: np.ndarray
    excited: np.ndarray
    poles: tuple


def identify(f: np.ndarray, H: np.ndarray, sys: linear.LinearSystem, md: linear.Modes, ids, b: np.ndarray,
             J: np.ndarray, settings: HammerSettings, *, tolerance: float = 0.1, stable_only: bool = False
             ) -> Identification:
    """The modes of the accelerances ``H`` (channels × lines at ``f`` Hz) by LSCF per band and LSFD (sdypy-EMA).

    The model (``sys``, its modes ``md`` named ``ids``) guides the pick, as a test engineer's pre-test analysis
    does: its input ``b`` (13,) at the reference and the channels' rows ``J`` (channels × 13) give which modes
    the reference excites and the shapes the identified ones are matched to by MAC; near each of its poles the
    nearest physical LSCF pole within ``tolerance`` is taken. ``stable_only``: only poles that the lower orders
    repeat (:func:`_stable`) are candidates, for a test whose modes may lie far from the model's (an update).
    """
    import contextlib
    import io
    import types
    import warnings

    from sdypy import EMA

    from ..util.mac import mac as mac_of

    with np.errstate(all="ignore"):
        R = np.where(f > 0, H / (2j * np.pi * np.where(f > 0, f, 1.0)) ** 2, 0.0)
    settings = identification_bands(settings, md.frequency_hz)  # the model's bands where the settings give none
    lo, hi = settings.band_hz
    share, pole_hz = _excitation(sys, md, b, J)
    excited = share >= settings.excitation_threshold
    order = np.argsort(md.frequency_hz)
    targets = [k for k in order if excited[k] and lo < pole_hz[k] < hi]
    found: dict[int, tuple] = {}
    shapes: dict[int, np.ndarray] = {}
    poles = []
    model_cols = J @ md.damped_shapes  # the damped system's complex shapes at the channels (channels × 13)
    # 1. Poles, band by band: LSCF, then near every model pole in the band the nearest physical pole, excited
    # or not. A test engineer keeps every stable pole of the chart, not only those of the modes of interest:
    # LSFD needs them all (a missing neighbour's response is forced onto the modes kept).
    picked = []  # (model mode k, LSCF pole, Hz, damping ratio)
    fits = []  # (band low, band high, form, sdypy model)
    for blo, bhi, band_order, form in settings.bands_hz:
        mine = [k for k in order if blo <= pole_hz[k] < bhi]
        if not mine:
            continue
        sel = f <= bhi  # LSCF takes the lines from 0 Hz and fits from ``lower``
        # LSCF's polynomial order must stay well below the number of lines (its Toeplitz blocks come from an
        # inverse FFT of the band): a quarter of 2·(lines − 1), even.
        n_poly = int(max(4, min(band_order, (2 * (int(sel.sum()) - 1)) // 8 * 2)))
        with warnings.catch_warnings(), contextlib.redirect_stderr(io.StringIO()):
            warnings.simplefilter("ignore")
            # Above the floor's rigid modes the FRFs are fitted as receptance (accelerance / (iω)²), whose falling
            # high end conditions LSCF better on this model's heavily damped modes; below 4 Hz as accelerance,
            # because dividing by ω² there magnifies the estimate's small errors near 0 Hz.
            ema = EMA.Model(frf=(R if form == "receptance" else H)[:, sel], freq=f[sel], lower=blo, upper=bhi,
                            pol_order_high=n_poly, frf_form=form)
            ema.get_poles(method="lscf", show_progress=False)
            guess = [float(pole_hz[k]) for k in mine]
        picks = _nearest_pole(ema, guess, tolerance, stable_only)
        for i, pk in enumerate(picks):
            if pk is not None:
                (o, idx), fn, xi = pk
                picked.append((mine[i], ema.all_poles[o][idx], fn, xi))
        poles += _stable_poles(_stability_chart(ema.all_poles, *settings.stability))
        fits.append((blo, bhi, ema))
    # 2. Modal constants, band by band, by LSFD with the poles of every band (the modes outside a band are
    # known, so they are fitted as modes rather than left to the residuals; its own lower and upper residuals
    # take what lies beyond all of them). A mode's constants come from the band that holds its pole.
    if picked and fits:
        every = types.SimpleNamespace(all_poles=[np.array([p[1] for p in picked])],
                                      pole_ind=np.array([[0, i] for i in range(len(picked))], dtype=int))
        for blo, bhi, ema in fits:
            with warnings.catch_warnings(), contextlib.redirect_stderr(io.StringIO()):
                warnings.simplefilter("ignore")
                _, A = ema.get_constants(method="lsfd", whose_poles=every)
            mac = mac_of(A, model_cols)  # (identified, 13)
            for col, (k, _, fn, xi) in enumerate(picked):
                j = int(np.argmax(mac[col]))
                # a pole paired beyond the tolerance (10 % by default) is another mode's.
                if blo <= pole_hz[k] < bhi and k in targets and abs(fn / pole_hz[k] - 1) < tolerance:
                    found[k] = (float(fn), float(xi), ids[j], float(mac[col, j]))
                    shapes[k] = A[:, col]
    return Identification(found, shapes, share, pole_hz, excited, tuple(poles))


def _nearest_pole(ema, guess, tolerance: float = 0.1, stable_only: bool = False) -> list:
    """Per guessed frequency: ((order, index) into ``ema.all_poles``, Hz, damping ratio) of its pole.

    Taken from LSCF's highest order among the physical poles (decaying, positive frequency), one pole per
    guess: the guesses and poles are paired by the assignment of least summed relative frequency distance, so
    two close guesses (radiator roll and intercooler bounce, 0.8 % apart) do not both take the nearer pole
    and leave the other one out of LSFD. None where the pole paired lies beyond ``tolerance`` of the guess.
    ``select_closest_poles`` (run before, for sdypy's stability chart) moves each guess to the mean of the
    stable poles within ±2 Hz before it picks, which on this model's clusters (three modes within 1.7 Hz at
    30–32 Hz) lands between modes, and its stability test (frequency and damping steady between orders)
    rejects the heavily damped modes (ζ up to 0.3) altogether.
    """
    from ..util.assignment import linear_sum_assignment

    top = len(ema.all_poles) - 1
    cand = np.asarray(ema.all_poles[top])
    phys = np.flatnonzero((cand.imag > 0) & (cand.real < 0))
    if stable_only:
        phys = phys[_stable(ema, cand[phys])]
    fr = np.abs(cand[phys]) / (2 * math.pi)
    g = np.asarray(guess, float)
    far = 10.0  # a pairing's cost beyond the tolerance: taken only where nothing nearer is left
    cost = np.minimum(np.abs(fr[None, :] / g[:, None] - 1), far)
    cost = np.hstack([cost, np.full((len(g), len(g)), far)])  # "no pole" columns, so that rows ≤ columns
    _, cols = linear_sum_assignment(cost)
    out = []
    for i, c in enumerate(cols):
        if c >= len(phys) or cost[i, c] >= tolerance:
            out.append(None)
            continue
        p = cand[phys[c]]
        out.append(((top, int(phys[c])), float(fr[c]), float(-p.real / abs(p))))
    return out


def _stable(ema, poles: np.ndarray, orders: int = 10, df: float = 0.01, dz: float = 0.2) -> np.ndarray:
    """Which of the highest order's ``poles`` at least half of the ``orders`` orders below repeat, within ``df``
    in frequency and ``dz`` in damping ratio (relative): a physical pole stays where it is as the order grows,
    a computational one moves. Measured on the hammer's seat test of a model with its modes moved by up to 7 %:
    every mode's pole repeats in 9 or 10 of 10 orders, all other poles but one in at most 1 (the pick,
    one pole per model pole and the nearest, passes that one over)."""
    f0, z0 = np.abs(poles) / (2 * math.pi), -poles.real / np.abs(poles)
    count = np.zeros(len(poles), int)
    lower = ema.all_poles[max(0, len(ema.all_poles) - 1 - orders):-1]
    for q in lower:
        q = np.asarray(q)
        q = q[(q.imag > 0) & (q.real < 0)]
        if not len(q):
            continue
        fq, zq = np.abs(q) / (2 * math.pi), -q.real / np.abs(q)
        near = np.abs(fq[None, :] / f0[:, None] - 1)
        j = np.argmin(near, axis=1)
        count += (near[np.arange(len(poles)), j] < df) & (np.abs(zq[j] / z0 - 1) < dz)
    return count >= max(1, len(lower)) / 2


def _stability_chart(all_poles, err_fn: float, err_xi: float) -> np.ndarray:
    """sdypy's stability chart of LSCF's poles, ``f_stable`` (Hz; 0 where a pole is not stable), as
    ``sdypy.EMA.Model.select_closest_poles(..., fn_temp=err_fn, xi_temp=err_xi)`` computes it.

    The same comparisons in the same order as ``sdypy.EMA.stabilization._stabilization`` (each order's poles
    with their conjugates dropped, frequency and damping compared with the order before it within ``err_fn`` and
    ``err_xi`` relative, the chart's empty entries set to 1e-10 as they are reached), so the same numbers, without
    its loops over pole pairs in Python and without the pick of ``select_closest_poles`` (a least-squares search per
    guess, whose result :func:`identify` does not use: :func:`_nearest_pole` picks).
    """
    nmax = len(all_poles)
    fn_temp = np.zeros((2 * nmax, nmax))
    xi_temp = np.zeros((2 * nmax, nmax))
    test_fn = np.zeros((2 * nmax, nmax), dtype=int)
    test_xi = np.zeros((2 * nmax, nmax), dtype=int)
    with np.errstate(all="ignore"):
        for n in range(nmax):
            sr = np.array(all_poles[n])
            fn = np.sign(np.imag(sr)) * np.abs(sr)  # sdypy.EMA.tools.complex_freq_to_freq_and_damp
            fn[fn == 0] = -1e-10
            xi = -sr.real / fn
            fn /= 2 * np.pi
            # _redundant_values: a pole within 1e-3 Hz of a later one (its conjugate) is dropped
            i, j = np.tril_indices(len(fn), -1)
            later = np.zeros((len(fn), len(fn)), dtype=int)
            later[i, j] = np.abs(fn[i] - fn[j]) < 1e-3
            keep = np.sum(later, axis=0) < 1
            fn, xi = fn[keep], xi[keep]
            if n == 1:
                fn_temp[:len(fn), 0] = fn
                xi_temp[:len(fn), 0] = xi
            elif len(fn):
                prev_f, prev_x = fn_temp[:, n - 2], xi_temp[:, n - 2]  # views: sdypy fills the zeros in place
                prev_f[prev_f == 0] = 1e-10
                prev_x[prev_x == 0] = 1e-10
                near_f = np.abs((fn[:, None] - prev_f[None, :]) / prev_f[None, :]) < err_fn
                near_x = np.abs((xi[:, None] - prev_x[None, :]) / prev_x[None, :]) < err_xi
                fn_temp[:len(fn), n - 1] = fn
                xi_temp[:len(fn), n - 1] = xi
                test_fn[:len(fn), n - 1] = np.sum(near_f[:, :2 * n], axis=1)
                test_xi[:len(fn), n - 1] = np.sum(near_x[:, :2 * n], axis=1)
        f_stable = fn_temp * ((test_fn > 0) & (test_xi > 0) & (xi_temp > 0))
    f_stable[f_stable != f_stable] = 0
    return f_stable


def _stable_poles(fs: np.ndarray) -> list[tuple]:
    """(order, frequency, damping) of the poles of the stability chart ``fs`` (:func:`_stability_chart`)."""
    out = []
    for i, j in zip(*np.nonzero(fs > 0)):  # the conjugate poles (negative frequencies) are not charted
        out.append((int(j), float(fs[i, j]), 0.0))
    return out
