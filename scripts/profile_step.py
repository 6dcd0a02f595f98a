"""Where a MuJoCo idle step spends its time, and what makes RK4 as fast as scipy's DOP853 at the same accuracy.

    uv run python scripts/profile_step.py [--json] [--repeat N]

On the shipped model, 10 s from rest: (1) MuJoCo's own stage timers over a Python mj_step loop (its timer callback,
a Python call, inflates them: read their shares) and its stage functions timed one by one; (2) rollout
timings of one 10 s trajectory with one setting changed at a time (steps per period, sensors, the display and
measurement sites, spatial or fixed tendons, the integrator); (3) scipy's solve_ivp DOP853 on the same linear
equations (x' = A x + b(t), the model's linearisation) at the loosest tolerance with the same accuracy; (4) a batch
of trajectories in rollout with one and two threads. Two drives: the paper's single 27.7 Hz tone on the pitch, and
every engine order 0.5…6 as a wrench on the powertrain (xfrc_applied, :mod:`suv_mj.dynamics.drive`).

Accuracy is the same yardstick for every method: each order's level in each axis over the last whole engine cycles
of the 10 s (about 1 s) against the exact solution of the same linear initial-value problem (modal closed form,
transient included); a setting qualifies when every one is within 0.1 dB. Timings are the least CPU time of
``--repeat`` interleaved runs, each ratio against a baseline in the same process (the machine is shared: compare
ratios, not absolute times; the threads' comparison is in wall time).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time

import numpy as np

TOLERANCE_DB = 0.1
DURATION = 10.0
RK4_STEPS = (8, 10, 12, 13, 14, 16, 18, 20, 24, 30, 36, 48, 72)
EULER_STEPS = (36, 72, 144, 288, 576)
RTOLS = (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 1e-7, 1e-8)
ORDERS = np.arange(1, 13) / 2


def least_times(fns: dict, repeat: int) -> dict:
    """The least CPU seconds (``time.process_time``: this process's own time) of each callable over ``repeat``
    runs, the callables interleaved round by round so that a drift in the machine's speed falls on all alike. On a
    shared machine the other processes only ever add time (caches, memory bandwidth): the least is the estimate
    that varies least from run to run."""
    for fn in fns.values():
        fn()
    times = {k: [] for k in fns}
    for _ in range(repeat):
        for k, fn in fns.items():
            t0 = time.process_time()
            fn()
            times[k].append(time.process_time() - t0)
    return {k: min(v) for k, v in times.items()}


def variant_xml(model, spp: int, *, fixed_tendons: bool = False, strip_sites: bool = False, sensors=True) -> str:
    """The model's MJCF at ``spp`` steps a 27.7 Hz period, with its spatial tendons replaced by fixed tendons on
    their linearised elongation rows (the same K and C) and/or the sites and geoms no tendon or sensor uses removed."""
    from lxml import etree

    from suv_mj.dynamics import mjcf, linear
    from suv_mj.model import Override

    m = model.with_overrides([Override("set", "solver.steps_per_period", spp)])
    root = etree.fromstring(mjcf.generate(m).encode())
    if fixed_tendons:
        rows = linear.linearize(m).connector_rows
        names = m.structure.coordinates
        tendon = root.find("tendon")
        for sp in list(tendon):
            if not isinstance(sp.tag, str):
                continue
            fixed = etree.SubElement(tendon, "fixed", name=sp.get("name"), stiffness=sp.get("stiffness"),
                                     damping=sp.get("damping"), springlength="0")
            for j, c in zip(names, rows[sp.get("name")]):
                if abs(c) > 1e-14:
                    etree.SubElement(fixed, "joint", joint=j, coef=format(float(c), ".17g"))
            tendon.remove(sp)
    if strip_sites:
        used = {s.get("site") for s in root.iter("site") if s.get("site")} | {"seat"}  # tendon paths, sensors
        for el in list(root.iter("site", "geom")):
            if el.getparent().tag in ("body", "worldbody") and (el.tag == "geom" or el.get("name") not in used):
                el.getparent().remove(el)
    if not sensors:
        flag = root.find("option/flag")
        flag.set("sensor", "disable")
    return etree.tostring(root, encoding="unicode")


class Problem:
    """One drive on the linear equations: generalised force amplitudes per tone, the exact seat acceleration."""

    def __init__(self, model, system, freqs, q_hat):
        from suv_mj.dynamics import drive

        self.system, self.freqs, self.q_hat = system, np.asarray(freqs), np.asarray(q_hat, complex)
        n = len(system.M)
        seat = model.seat
        self.jp = drive.point_jacobian(system, model.bodies[seat.body].com, seat.body, seat.point)
        self.A = system.state_matrix
        minv = np.linalg.inv(system.M)
        self.bq = self.q_hat @ minv.T  # (K, n): M⁻¹Q̂ per tone
        self.n = n
        lam, V = np.linalg.eig(self.A)
        self.lam, self.V, self.Vinv = lam, V, np.linalg.inv(V)
        w = 2 * np.pi * self.freqs
        # steady state per tone: x̂ = (iω − A)⁻¹ [0; M⁻¹Q̂]
        rhs = np.concatenate([np.zeros_like(self.bq), self.bq], axis=1)
        self.x_hat = np.array([np.linalg.solve(1j * wk * np.eye(2 * n) - self.A, r) for wk, r in zip(w, rhs)])

    def force(self, t):
        """(len(t), n) M⁻¹Q(t)."""
        e = np.exp(2j * np.pi * np.outer(np.atleast_1d(t), self.freqs))
        return np.real(e @ self.bq)

    def exact_accel(self, t) -> np.ndarray:
        """(len(t), 3) seat acceleration of the exact solution from rest: steady state plus the modal transient."""
        t = np.asarray(t)
        e = np.exp(2j * np.pi * np.outer(t, self.freqs))
        x_ss0 = np.real(self.x_hat.sum(axis=0))
        coeff = self.Vinv @ (-x_ss0)
        xdot_tr = np.real((np.exp(np.outer(t, self.lam)) * (self.lam * coeff)) @ self.V.T)
        w = 2 * np.pi * self.freqs
        xdot_ss = np.real((e * 1j * w) @ self.x_hat)
        return (xdot_ss + xdot_tr)[:, self.n:] @ self.jp.T

    def rhs(self):
        A, bq, freqs, n = self.A, self.bq, 2 * np.pi * self.freqs, self.n

        def f(t, x):
            out = A @ x
            out[n:] += np.real(np.exp(1j * freqs * t) @ bq)
            return out

        return f


def shipped_model(model):
    """The shipped model compiled as it is (its own steps per period)."""
    import mujoco

    return mujoco.MjModel.from_xml_string(variant_xml(model, model.solver.steps_per_period))


def levels(accel, dt, cycle_s):
    """(K, 3) complex amplitudes of each order over the last whole cycles (≈ 1 s) of ``accel`` sampled at ``dt``."""
    from suv_mj.dynamics import spectrum

    per_cycle = cycle_s / dt
    cycles = max(1, int(1.0 / cycle_s))
    n = int(round(cycles * per_cycle))
    return spectrum.bin_amplitudes(np.asarray(accel)[-n:], np.rint(2 * ORDERS * cycles).astype(int))


def error_db(got, ref, floor_db=80.0):
    """max |dB| over the components within ``floor_db`` of the largest (those that carry a signal)."""
    mag = np.abs(ref)
    keep = mag > mag.max() * 10 ** (-floor_db / 20)
    return float(np.max(np.abs(20 * np.log10(np.abs(got[keep]) / mag[keep]))))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args(argv)
    import mujoco
    from mujoco import rollout
    from scipy.integrate import solve_ivp

    from suv_mj.dynamics import drive, linear, mjcf, simulate
    from suv_mj.model import load
    from suv_mj.model.excitation import gas_torque_amplitude

    model = load()
    system = linear.linearize(model)
    f2 = model.excitation.frequency
    cycle_s = 2 * model.excitation.order / f2  # one 720° cycle
    out: dict = {"machine": {"mujoco": mujoco.__version__}}
    mujoco.set_mju_user_warning(lambda msg: None)

    # ---- drives: the single tone (the motor, B) and every order (a random 1 N / 0.2 N·m wrench per order)
    amp = gas_torque_amplitude(model.excitation)
    single = Problem(model, system, [f2], [system.B * amp / 1j])  # amp·sin = Re(−i·amp e^{iωt})
    rng = np.random.default_rng(3)
    force = rng.normal(size=(12, 3)) * np.exp(2j * np.pi * rng.uniform(size=(12, 3)))
    moment = 0.2 * rng.normal(size=(12, 3)) * np.exp(2j * np.pi * rng.uniform(size=(12, 3)))
    freqs = ORDERS * f2 / model.excitation.order
    multi = Problem(model, system, freqs, drive.generalised_force(system, "powertrain", force, moment))
    wrench = np.hstack([force, moment])
    # The exact levels depend on the sampling grid only through the window; compare on each method's own grid.

    def run_mujoco(mjm, kind):
        dt = mjm.opt.timestep
        n = int(round(DURATION / dt))
        data = [mujoco.MjData(mjm)]
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        x0 = np.empty(mujoco.mj_stateSize(mjm, spec))
        mujoco.mj_getState(mjm, data[0], x0, spec)
        if kind == "single":
            ctrl, cs = simulate.zoh_samples(amp, f2, dt, 0, n)[None, :, None], mujoco.mjtState.mjSTATE_CTRL
        else:
            u = drive.hold_corrected(freqs, wrench, dt, 0, n)
            ctrl = drive.xfrc_controls(mjm, "powertrain", u[:, :3], u[:, 3:])[None]
            cs = mujoco.mjtState.mjSTATE_XFRC_APPLIED

        def go():
            return rollout.rollout(mjm, data, x0[None], ctrl, control_spec=cs)[1][0]

        sens = go()
        adr = mjm.sensor(mjcf.SEAT_ACCEL).adr[0]
        return go, sens[:, adr:adr + 3], dt

    def accuracy(prob, accel, dt):
        t = np.arange(len(accel)) * dt
        return error_db(levels(accel, dt, cycle_s), levels(prob.exact_accel(t), dt, cycle_s))

    results = {}
    for kind, prob in (("single", single), ("every order", multi)):
        runs = {}  # label → (callable, samples, error dB or None)
        coarsest = None
        for spp in RK4_STEPS:  # (2) RK4's steps per period: the coarsest within tolerance
            go, accel, dt = run_mujoco(mujoco.MjModel.from_xml_string(variant_xml(model, spp)), kind)
            if accuracy(prob, accel, dt) < TOLERANCE_DB:
                coarsest = spp
                break
        base = f"RK4, {coarsest} steps/period (coarsest within {TOLERANCE_DB} dB)"
        for label, kw in ((base, {}), ("sensors off (the seat from the states afterwards)", dict(sensors=False)),
                          ("unused sites and display geoms removed", dict(strip_sites=True)),
                          ("fixed tendons on the linearised rows (the same K, C)", dict(fixed_tendons=True)),
                          ("fixed tendons, sites removed", dict(fixed_tendons=True, strip_sites=True)),
                          ("fixed tendons, sites removed, sensors off",
                           dict(fixed_tendons=True, strip_sites=True, sensors=False))):
            go, accel, dt = run_mujoco(mujoco.MjModel.from_xml_string(variant_xml(model, coarsest, **kw)), kind)
            name = label if label == base else f"RK4 {coarsest}, {label}"
            runs[name] = (go, len(accel), accuracy(prob, accel, dt) if kw.get("sensors", True) else None)
        go, accel, dt = run_mujoco(shipped_model(model), kind)
        runs[f"RK4, {model.solver.steps_per_period} steps/period (the shipped model)"] = (
            go, len(accel), accuracy(prob, accel, dt))
        for name in ("Euler", "implicitfast"):
            for spp in EULER_STEPS:
                xml = variant_xml(model, spp).replace('integrator="RK4"', f'integrator="{name}"')
                go, accel, dt = run_mujoco(mujoco.MjModel.from_xml_string(xml), kind)
                err = accuracy(prob, accel, dt)
                if err < TOLERANCE_DB:
                    runs[f"{name}, {spp} steps/period (coarsest within {TOLERANCE_DB} dB)"] = (go, len(accel), err)
                    break
        # (3) DOP853 and RK45 on the same linear equations, output on the 36-steps-a-period grid
        dt_out = 1 / (f2 * 36)
        t_eval = np.arange(int(round(DURATION / dt_out))) * dt_out
        nfev = {}
        for method in ("DOP853", "RK45"):
            for rtol in RTOLS:
                def solve(method=method, rtol=rtol):
                    return solve_ivp(prob.rhs(), (0, t_eval[-1]), np.zeros(2 * prob.n), method=method, rtol=rtol,
                                     atol=rtol * 1e-6, t_eval=t_eval)

                sol = solve()
                xdot = np.array([prob.rhs()(t, x) for t, x in zip(sol.t, sol.y.T)])
                err = accuracy(prob, xdot[:, prob.n:] @ prob.jp.T, dt_out)
                if err < TOLERANCE_DB:
                    label = f"solve_ivp {method}, rtol {rtol:g} (loosest within {TOLERANCE_DB} dB)"
                    runs[label] = (solve, None, err)
                    nfev[label] = int(sol.nfev)
                    break
        seconds = least_times({k: v[0] for k, v in runs.items()}, args.repeat)
        rows = []
        for label, (_, steps, err) in runs.items():
            row = {"setting": label, "cpu_s": seconds[label], "vs_base": seconds[label] / seconds[base],
                   "error_db": err}
            if steps:
                row["us_per_step"] = 1e6 * seconds[label] / steps
            if label in nfev:
                row["rhs_evaluations"] = nfev[label]
            rows.append(row)
        results[kind] = rows

    # (1) the stage timers of one RK4 step (a Python loop: MuJoCo's timer callback itself costs time)
    mjm = shipped_model(model)
    d = mujoco.MjData(mjm)
    clock = time.perf_counter
    mujoco.set_mjcb_time(lambda: clock() * 1e6)
    for k in range(3000):
        d.ctrl[0] = amp * math.sin(0.17 * k)
        mujoco.mj_step(mjm, d)
    mujoco.set_mjcb_time(None)
    names = [str(mujoco.mjtTimer(i)).split(".")[-1].removeprefix("mjTIMER_").lower() for i in range(mujoco.mjtTimer.mjNTIMER)]
    stages = {nm: {"calls_per_step": d.timer[i].number / 3000,
                   "us_per_call": d.timer[i].duration / max(1, d.timer[i].number)}
              for i, nm in enumerate(names) if d.timer[i].number}
    # (1b) the same stages as MuJoCo's functions called one by one from Python, CPU time a call: each includes
    # the binding's call cost, which the near-empty mj_fwdConstraint (constraints are disabled) shows
    functions = {}
    for label, kw in (("as shipped", {}), ("fixed tendons, sites removed", dict(fixed_tendons=True, strip_sites=True))):
        mjv = mujoco.MjModel.from_xml_string(variant_xml(model, model.solver.steps_per_period, **kw))
        dv = mujoco.MjData(mjv)
        dv.qpos[:], dv.qvel[:] = 1e-4, 1e-3
        mujoco.mj_forward(mjv, dv)
        calls = {name: getattr(mujoco, name) for name in (
            "mj_fwdConstraint", "mj_kinematics", "mj_comPos", "mj_tendon", "mj_makeM", "mj_factorM", "mj_fwdPosition",
            "mj_fwdVelocity", "mj_passive", "mj_fwdAcceleration", "mj_rnePostConstraint", "mj_sensorAcc", "mj_forward")}
        per = least_times({k: (lambda fn=fn: [fn(mjv, dv) for _ in range(2000)]) for k, fn in calls.items()},
                           args.repeat)
        step = mujoco.MjData(mjv)
        per["mj_step"] = least_times({"s": lambda: [mujoco.mj_step(mjv, step) for _ in range(2000)]}, args.repeat)["s"]
        functions[label] = {k: 1e6 * v / 2000 for k, v in per.items()}
    # (4) threads in rollout: 32 trajectories of the shipped model (wall time: the threads run side by side)
    shipped = shipped_model(model)
    data2 = [mujoco.MjData(shipped) for _ in range(2)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(shipped, spec))
    mujoco.mj_getState(shipped, data2[0], x0, spec)
    n = int(round(3.0 / shipped.opt.timestep))
    ctrl = np.broadcast_to(simulate.zoh_samples(amp, f2, shipped.opt.timestep, 0, n)[None, :, None], (32, n, 1)).copy()
    x0s = np.repeat(x0[None], 32, axis=0)
    threads = {}
    for k in (1, 2):
        rollout.rollout(shipped, data2[:k], x0s, ctrl)
        wall = []
        for _ in range(max(1, args.repeat // 2)):
            t0 = time.perf_counter()
            rollout.rollout(shipped, data2[:k], x0s, ctrl)
            wall.append(time.perf_counter() - t0)
        threads[k] = statistics.median(wall)
    out.update(results=results, stages=stages, functions=functions,
               threads={"trajectories": 32, "seconds_each": 3.0, "one_thread_s": threads[1],
                        "two_threads_s": threads[2], "speed_up": threads[1] / threads[2]})
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    for kind, rows in results.items():
        print(f"\n10 s from rest, {kind}: accuracy = every order and axis within {TOLERANCE_DB} dB of the exact solution")
        for r in rows:
            extra = f"  {r['us_per_step']:.1f} us/step" if "us_per_step" in r else f"  {r.get('rhs_evaluations')} rhs"
            ratio = f"  {r['vs_base']:.2f}x base"
            err = "" if r["error_db"] is None else f"  err {r['error_db']:.3f} dB"
            print(f"  {r['setting']:<75s} {1e3 * r['cpu_s']:8.1f} ms{extra}{ratio}{err}")
    print("\nMuJoCo's stage timers, shipped model (RK4 36), Python mj_step loop with the timer callback:")
    for nm, s in stages.items():
        print(f"  {nm:<16s} {s['calls_per_step']:4.1f} calls/step  {s['us_per_call']:7.2f} us/call")
    print("\nMuJoCo's functions one by one (us a call, CPU time, each with the binding's call cost):")
    for label, per in functions.items():
        print(f"  {label}: " + ", ".join(f"{k.removeprefix('mj_')} {v:.2f}" for k, v in per.items()))
    th = out["threads"]
    print(f"\nrollout of 32 x 3 s: one thread {th['one_thread_s']:.3f} s, two threads {th['two_threads_s']:.3f} s "
          f"(x{th['speed_up']:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
