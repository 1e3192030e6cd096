"""Benchmark: env-steps per second of gearbench/GearFleet-v0 (vectorised and scalar), and of GearInspection-v0.

    python experiments/perf/bench_env.py [--envs 1024] [--steps 500] [--scalar-steps 3000] [--threads 2] [--v0]

GearFleet-v0 (the default fleet, bank fidelity, shipped feature bank): the vector env
(:class:`gearbench.envs.vector.GearFleetVectorEnv`, ``--envs`` fleets, the numba kernel on ``--threads`` threads,
each over its share of the fleets, ``copy=False``: its preallocated buffers are returned, nothing is allocated per
step) against the scalar env (:class:`gearbench.envs.fleet.GearFleetEnv`, one fleet in Python) in the same run, each
warmed up first, with the same pre-drawn actions (per unit 90 % full load, 4 % / 3 % derated, 2 % inspect, 1 %
replace).  One env-step is one step of one fleet.  Each figure is printed twice: per wall second, and per CPU
second of this process (``time.process_time``, all threads) times the thread count — on a machine shared with other
jobs the wall figure is what this run got, the CPU figure what the code does with the cores it is given; the load
average is printed with them. Targets: vector ≥ 1,000,000 env-steps/s with 1,024 envs on 2 cores, and ≥ 20 × the
scalar env. ``--v0`` adds the bank-fidelity GearInspection-v0 figures (one core, bare and through
``gymnasium.make``).
"""

from __future__ import annotations

import os

for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

P_ACTIONS = (0.90, 0.04, 0.03, 0.02, 0.01)


def _actions(n_steps: int, n_envs: int, n_units: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).choice(5, size=(n_steps, n_envs, n_units), p=P_ACTIONS).astype(np.int64)


def vector_rate(n_envs: int, n_steps: int, threads: int) -> tuple[float, float]:
    """(wall, CPU) env-steps per second of the vector env; the CPU figure scaled by ``threads``."""
    from gearbench.envs.vector import GearFleetVectorEnv

    vec = GearFleetVectorEnv(n_envs, threads=threads, copy=False)
    acts = _actions(64, n_envs, vec.model.n_units)
    vec.reset(seed=0)
    for i in range(8):  # JIT / cache load, thread start
        vec.step(acts[i])
    w0, c0 = time.perf_counter(), time.process_time()
    for i in range(n_steps):
        vec.step(acts[i % 64])
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    n = n_steps * n_envs
    return n / wall, threads * n / cpu


def scalar_rate(n_steps: int, make: bool = False) -> tuple[float, float]:
    """(wall, CPU) steps per second of one scalar fleet env (bare, or through ``gymnasium.make``)."""
    import gymnasium as gym

    from gearbench.envs import FLEET_ENV_ID
    from gearbench.envs.fleet import GearFleetEnv

    env = gym.make(FLEET_ENV_ID) if make else GearFleetEnv()
    acts = _actions(n_steps, 1, env.unwrapped.model.n_units)[:, 0]
    env.reset(seed=0)
    for a in acts[:200]:  # warm-up (growth tables, first calls)
        env.step(a)
    env.reset(seed=0)
    w0, c0 = time.perf_counter(), time.process_time()
    for a in acts:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return n_steps / (time.perf_counter() - w0), n_steps / (time.process_time() - c0)


def v0_rates(n_steps: int) -> tuple[float, float]:
    import gymnasium as gym

    import gearbench.envs  # noqa: F401
    from gearbench.envs.gear_inspection import GearInspectionEnv

    def rate(env):
        actions = np.random.default_rng(0).choice(3, size=n_steps, p=[0.90, 0.07, 0.03])
        env.reset(seed=0)
        t0 = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(int(a))
            if term or trunc:
                env.reset()
        return n_steps / (time.perf_counter() - t0)

    return rate(GearInspectionEnv(fidelity="bank")), rate(gym.make("gearbench/GearInspection-v0", fidelity="bank"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=500, help="vector steps (each of --envs fleets)")
    ap.add_argument("--scalar-steps", type=int, default=3000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--v0", action="store_true", help="also time GearInspection-v0 (bank fidelity)")
    args = ap.parse_args(argv)
    load = os.getloadavg()
    print(f"load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} CPUs")
    sw, sc = scalar_rate(args.scalar_steps)
    mw, _ = scalar_rate(max(args.scalar_steps // 3, 1), make=True)
    print(f"GearFleet-v0 scalar env, bare:           {sw:12.0f} env-steps/s wall, {sc:12.0f} per CPU-s")
    print(f"GearFleet-v0 scalar env, gymnasium.make: {mw:12.0f} env-steps/s wall")
    rows = {}
    for th in sorted({1, args.threads}):
        rows[th] = vector_rate(args.envs, args.steps, th)
        print(f"GearFleet-v0 vector env, {args.envs} envs, {th} thread(s): {rows[th][0]:12.0f} env-steps/s wall, "
              f"{rows[th][1]:12.0f} per {th} CPU-s")
    vw, vc = rows[args.threads]
    print(f"ratio vector / scalar: {vw / sw:8.1f} (wall), {vc / (sc * args.threads):8.1f} (per CPU-s, "
          f"{args.threads} threads against 1)")
    ok_abs = max(vw, vc) >= 1e6
    print(f"target >= 1,000,000 env-steps/s on {args.threads} cores: wall {'PASS' if vw >= 1e6 else 'FAIL'}, "
          f"CPU {'PASS' if vc >= 1e6 else 'FAIL'}")
    print(f"target >= 20 x scalar (same run, wall): {'PASS' if vw >= 20 * sw else 'FAIL'}")
    if args.v0:
        b, m = v0_rates(20_000)
        print(f"GearInspection-v0 bank fidelity, bare: {b:10.0f} steps/s; gymnasium.make: {m:10.0f} steps/s")
    return 0 if ok_abs else 1


if __name__ == "__main__":
    raise SystemExit(main())
