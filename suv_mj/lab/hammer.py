"""A virtual hammer test in MuJoCo's time domain: force pulses, accelerations, H1 FRFs (pyFRF), the modes they hold.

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

Modes: from the FRFs alone (:mod:`suv_mj.lab.identification` on :mod:`suv_mj.lab.ema`): stabilisation charts of
LSCF in two staggered grids of bands, the stable poles both grids hold, modal constants by LSFD around each; then
each identified mode is paired with a model mode by frequency (within ±30 %) and shape (MAC ≥ 0.5) together, the
rule ``compare-test`` and ``update`` use. The model plans the test (the analysed band: from a third of the lowest
natural frequency to 15 % above the highest, :func:`identification_bands`; which modes the hit excites) and names
what was found; it never picks a pole. A test identifies the damped system's poles, so a mode's frequency is
compared with |λ|/2π of the linear system's damped eigenvalue (the undamped frequency of eq. 26 is listed beside
it). A mode is identified when its pole lies within 0.5 % of the model's and its shape has MAC ≥ 0.95 with the
model's; otherwise its status says why not (not excited at the hammer point, outside the band, no identified mode
pairs with it, or one that blends it with an overlapping neighbour the test did not find).
"""

from __future__ import annotations

import math
from pathlib import Path
from dataclasses import dataclass

import numpy as np

from ..dynamics import linear, mjcf
from ..analyses import modeid
from ..analyses.reference import ReferenceColumn
from . import uff
from ..model import Model, ModelError
from ..analyses.points import Point
from ..util.numbers import fixed, signed, significant
from .ema import EmaSettings
from .identification import Identification, analysed_band, identify
from .pairing import FREQUENCY_WINDOW, MIN_MAC

#: Contact times a modal hammer has (s), both ends included: a steel tip (0.5 ms) to a soft rubber tip (50 ms).
CONTACT_RANGE_S = (0.5e-3, 50e-3)
#: Seeds of the force levels and the noise: the bounds of ``study --seed`` (numpy takes any integer of 0 or above).
SEED_RANGE = (0, 2**32 - 1)

#: The acceptance of an identified mode: its pole within this of the model's (relative), its MAC at least this.
ACCEPT_FREQUENCY = 0.005
ACCEPT_MAC = 0.95

__all__ = ["ACCEPT_FREQUENCY", "ACCEPT_MAC", "CONTACT_RANGE_S", "SEED_RANGE", "HammerMode", "HammerSettings",
           "HammerTest", "Identification", "hammer_test", "identification_bands", "identify", "pulse"]


@dataclass(frozen=True)
class HammerSettings:
    """How the virtual test is run (SI).

    ``contact_s`` pulse length (half-sine), ``peak_force_n``, ``sample_rate`` (Hz, also MuJoCo's step),
    ``duration_s`` per hit, ``hits`` averaged, ``noise`` relative RMS measurement noise, ``seed``,
    ``band_hz`` (low, high) shown, identified and written to UFF (None: from the model's modes,
    :func:`identification_bands`), ``ema`` how the modes are identified (:class:`~suv_mj.lab.ema.EmaSettings`),
    ``window`` and ``min_mac`` the pairing rule (relative frequency window, least MAC), ``zero_padding`` factor of
    the FFT, ``excitation_threshold`` share below which a mode is not excited at the hammer point.
    """

    contact_s: float = 3e-3
    peak_force_n: float = 200.0
    sample_rate: float = 2000.0
    duration_s: float = 8.0
    hits: int = 4
    noise: float = 0.005
    seed: int = 0
    band_hz: tuple | None = None
    ema: EmaSettings = EmaSettings()
    window: float = FREQUENCY_WINDOW
    min_mac: float = MIN_MAC
    zero_padding: int = 4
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
        if not (math.isfinite(self.window) and 0.01 <= self.window <= 1.0):
            raise ModelError(f"--frequency-window {100 * self.window:g}: choose 1-100 (%)")
        if not (math.isfinite(self.min_mac) and 0.0 < self.min_mac <= 1.0):
            raise ModelError(f"--min-mac {self.min_mac:g}: choose 0 < MAC <= 1")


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
    reason: str | None = None
    frequency_sigma: float | None = None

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
                "frequency_uncertainty_percent": None if self.frequency_sigma is None else 100 * self.frequency_sigma,
                "status": self.status, "meets_acceptance": self.meets_acceptance}

    @property
    def meets_acceptance(self) -> bool:
        """Identified within 0.5 % of the linear pole frequency, its shape MAC ≥ 0.95 with its own model mode
        (:data:`ACCEPT_FREQUENCY`, :data:`ACCEPT_MAC`)."""
        return (self.frequency_hz is not None and abs(self.frequency_error_percent) <= 100 * ACCEPT_FREQUENCY
                and self.mac is not None and self.mac >= ACCEPT_MAC)

    @property
    def status(self) -> str:
        if self.frequency_hz is None:
            if self.outside_band:
                return "excited, outside the identification band" if self.excited else "outside the identification band"
            if not self.excited:
                return "not excited at the hammer point"
            return f"excited, not identified: {self.reason}" if self.reason else "excited, not identified"
        if self.meets_acceptance:
            return "identified"
        if abs(self.frequency_error_percent) > 100 * ACCEPT_FREQUENCY:
            return f"identified, frequency off by more than {100 * ACCEPT_FREQUENCY:g} %"
        return f"identified, MAC below {ACCEPT_MAC:g}"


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
    bands: tuple = ()  # the identification's bands (lab.ema.EmaBand), both grids
    unpaired: tuple = ()  # (Hz, why) of the identified modes no model mode took

    def to_dict(self) -> dict:
        s = self.settings
        return {"point": self.point.to_dict(),
                "settings": {"contact_s": s.contact_s, "pulse": "half-sine", "peak_force_n": s.peak_force_n,
                             "sample_rate_hz": s.sample_rate, "duration_s": s.duration_s, "hits": s.hits,
                             "noise_relative_rms": s.noise, "seed": s.seed, "window": "rectangular (none)",
                             "averaging": f"linear over {s.hits} hits", "estimator": "H1 (pyFRF)",
                             "identification": "LSCF stabilisation charts in two staggered grids of bands, the "
                                               "poles both hold, LSFD around each (lab.ema)",
                             "band_hz": list(s.band_hz), "max_order": s.ema.max_order,
                             "frequency_window_percent": 100 * s.window, "min_mac": s.min_mac,
                             "excitation_threshold": s.excitation_threshold},
                "channels": len(self.channels),
                "modes": [{**m.to_dict(), **({self.reference.key: m.reference_hz} if self.reference else {})}
                          for m in self.modes],
                "identified": sum(m.identified for m in self.modes),
                "meeting_acceptance": [m.id for m in self.modes if m.meets_acceptance],
                "excited_below_35_hz": [m.id for m in self.modes if m.excited and m.model_pole_frequency_hz < 35],
                "not_excited": [m.id for m in self.modes if not m.excited],
                "bands": [b.to_dict() for b in self.bands],
                "unpaired": [{"frequency_hz": fr, "reason": why} for fr, why in self.unpaired], "wall_s": self.wall_s}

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
        for fr, why in self.unpaired:
            lines.append(f"identified at {fixed(fr, 3)} Hz, paired with no model mode: {why}")
        if self.bands:
            lines.append("bands (LSCF stabilisation charts; grid 2 staggered by half a band): "
                         + "; ".join(f"{significant(b.low_hz, 3)}-{significant(b.high_hz, 3)} Hz model order "
                                     f"{b.model_order} (of {b.order}), {b.stable} stable, {len(b.kept)} kept"
                                     for b in self.bands if b.grid == 1))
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

    def save(self, folder) -> Path:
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
    ident = identify(f, H, sys, md, ids, rows[0], J, settings.band_hz, ema=settings.ema,
                     excitation_threshold=settings.excitation_threshold, window=settings.window,
                     min_mac=settings.min_mac,
                     # noise-free, a pole that wanders by more than the acceptance is not reported as identified;
                     # with noise a mode is reported with its uncertainty
                     max_sigma=ACCEPT_FREQUENCY if settings.noise == 0 else None)
    share, pole_hz, excited, found = ident.share, ident.pole_hz, ident.excited, ident.found
    order = np.argsort(md.frequency_hz)
    modes = []
    for k in order:
        fk = found.get(k)
        modes.append(HammerMode(ids[k], float(md.frequency_hz[k]), float(pole_hz[k]), float(md.damping_ratio[k]),
                                float(share[k]), bool(excited[k]), fk[0] if fk else None, fk[1] if fk else None,
                                fk[2] if fk else None, fk[3] if fk else None,
                                reference.get(ids[k]) if reference else None, not lo < pole_hz[k] < hi,
                                ident.reasons.get(k), ident.sigma.get(k)))
    unpaired = tuple((m.frequency_hz, why) for m, why in ident.unpaired)
    return HammerTest(settings, point, nodes, tuple(channels), f, H, coh, forces[0], tuple(modes), ident.poles,
                      time.perf_counter() - t0, reference, ident.ema.bands, unpaired)


def identification_bands(settings: HammerSettings, frequency_hz) -> HammerSettings:
    """``settings`` with the analysed band from the model's natural frequencies (Hz) where it is not given
    (:func:`suv_mj.lab.identification.analysed_band`: a third of the lowest to 15 % above the highest, at most a
    quarter of the sample rate; the paper's model 0.3-50 Hz). The bands inside it come from the data."""
    from dataclasses import replace

    if settings.band_hz is not None:
        return settings
    return replace(settings, band_hz=analysed_band(frequency_hz, settings.duration_s, settings.sample_rate / 4))
