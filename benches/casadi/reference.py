#!/usr/bin/env python3
"""An independent implementation of SPEC.md in CasADi + IPOPT (the paper's own stack).

It shares no code with toast-rt: the rover, powered-descent and rendezvous NLPs are
written again here from the SPEC (sections 1-4, 8, 9), in the same stacking and row order, so that
instance files (and warm-start files) mean the same thing to both. Used to check
toast-solver's statuses and optimal costs and to compare IPOPT times on the same
machine in the same run.

    python3 benches/casadi/reference.py DIR_OR_FILES... [--out results.jsonl]

prints one JSON line per instance: file, problem, status, cost, iterations, solve_time_s
(CasADi's t_wall_total: the wall time of the IPOPT call, derivative evaluations included).
"""
import argparse
import glob
import json
import math
import os
import sys

import casadi as ca


def stage_vars(w, nx, nu, n_nodes):
    """Views z_t, u_t of the stacked w = (z_0, u_0, ..., z_{N-1})."""
    stride = nx + nu
    z = [w[t * stride: t * stride + nx] for t in range(n_nodes)]
    u = [w[t * stride + nx: t * stride + nx + nu] for t in range(n_nodes - 1)]
    return z, u


def rover(r_dist):
    N, nx, nu, tf = 61, 6, 2, 30.0
    dt = tf / (N - 1)
    L, k1, k2 = 2.7, 1.0, 1.0
    dmax, vmax, amax = math.pi / 2, 0.2778, 0.3
    w_jerk, w_acc = 0.5, 1.0
    n_w = N * nx + (N - 1) * nu
    w = ca.SX.sym("w", n_w)
    p = ca.SX.sym("p", 19)
    z, u = stage_vars(w, nx, nu, N)
    f = sum(w_jerk * (z[t + 1][3] - z[t][3]) ** 2 for t in range(N - 1)) + sum(w_acc * z[t][5] ** 2 for t in range(N))
    g, lbg, ubg = [z[0] - p[0:6]], [0.0] * 6, [0.0] * 6
    for t in range(N - 1):
        x, y, xi, d, v, a = [z[t][i] for i in range(6)]
        F = ca.vertcat(v * ca.cos(xi), v * ca.sin(xi), v / L * ca.tan(d), k1 * (u[t][0] - d), a, k2 * (u[t][1] - a))
        g.append(z[t + 1] - z[t] - dt * F)
        lbg += [0.0] * 6
        ubg += [0.0] * 6
    for t in range(1, N):
        for i in range(5):
            ox, oy = p[9 + 2 * i], p[10 + 2 * i]
            g.append(r_dist ** 2 - ((z[t][0] - ox) ** 2 + (z[t][1] - oy) ** 2))
            lbg.append(-ca.inf)
            ubg.append(0.0)
    g.append(z[N - 1][0:3] - p[6:9])
    lbg += [0.0] * 3
    ubg += [0.0] * 3
    lbx, ubx = [], []
    for t in range(N):
        lbx += [-ca.inf, -ca.inf, -ca.inf, -dmax, 0.0, -amax]
        ubx += [ca.inf, ca.inf, ca.inf, dmax, vmax, amax]
        if t < N - 1:
            lbx += [-dmax, -amax]
            ubx += [dmax, amax]

    def cold(theta):
        x0, y0, xi0 = theta[0:3]
        xg, yg, xig = theta[6:9]
        v = math.hypot(xg - x0, yg - y0) / tf
        w0 = []
        for t in range(N):
            if t == 0:
                w0 += list(theta[0:6])
            else:
                s = t / (N - 1)
                w0 += [x0 + s * (xg - x0), y0 + s * (yg - y0), xi0 + s * (xig - xi0), 0.0, v, 0.0]
            if t < N - 1:
                w0 += [0.0, 0.0]
        return w0

    return dict(w=w, p=p, f=f, g=ca.vertcat(*g), lbg=lbg, ubg=ubg, lbx=lbx, ubx=ubx, cold=cold, n_theta=19)


def pdg():
    N, nx, nu, tf = 21, 7, 3, 30.0
    dt = tf / (N - 1)
    grav, g0, isp = 3.72076, 9.80665, 225.0
    m_dry, tmin, tmax, vmax, w_u = 2200.0, 18e3, 48e3, 500.0, 1e6
    n_w = N * nx + (N - 1) * nu
    w = ca.SX.sym("w", n_w)
    p = ca.SX.sym("p", 7)
    z, u = stage_vars(w, nx, nu, N)
    f = sum(ca.dot(u[t], u[t]) * dt / w_u for t in range(N - 1))
    g, lbg, ubg = [z[0] - p], [0.0] * 7, [0.0] * 7
    for t in range(N - 1):
        r, v, m, T = z[t][0:3], z[t][3:6], z[t][6], u[t]
        F = ca.vertcat(v, T / m + ca.DM([0.0, 0.0, -grav]), -ca.sqrt(ca.dot(T, T)) / (isp * g0))
        g.append(z[t + 1] - z[t] - dt * F)
        lbg += [0.0] * 7
        ubg += [0.0] * 7
    for t in range(N):
        g.append(ca.dot(z[t][3:6], z[t][3:6]) / vmax ** 2)
        lbg.append(-ca.inf)
        ubg.append(1.0)
    for t in range(N - 1):
        g.append(ca.dot(u[t], u[t]) / tmax ** 2)
        lbg.append((tmin / tmax) ** 2)
        ubg.append(1.0)
    g.append(z[N - 1][0:6])
    lbg += [0.0] * 6
    ubg += [0.0] * 6
    lbx, ubx = [], []
    for t in range(N):
        lbx += [-ca.inf, -ca.inf, 0.0 if t < N - 1 else -ca.inf, -ca.inf, -ca.inf, -ca.inf, m_dry]
        ubx += [ca.inf] * 7
        if t < N - 1:
            lbx += [-tmax] * 3
            ubx += [tmax] * 3

    def cold(theta):
        w0, m = [], theta[6]
        for t in range(N):
            s = 1.0 - t / (N - 1)
            w0 += [s * x for x in theta[0:6]] + [m]
            if t < N - 1:
                w0 += [0.0, 0.0, 33e3]
                m -= dt * 33e3 / (isp * g0)
        return w0

    return dict(w=w, p=p, f=f, g=ca.vertcat(*g), lbg=lbg, ubg=ubg, lbx=lbx, ubx=ubx, cold=cold, n_theta=7)


def rendezvous(u_max_si):
    """SPEC section 9: Clohessy-Wiltshire in orbit time, keep-out ellipsoid, approach cone."""
    N, nx, nu = 101, 6, 3
    tf = 2 * math.pi
    dt = tf / (N - 1)
    mu, r_e = 3.986004415e14, 6.3781363e6
    n = math.sqrt(mu / (r_e + 416e3) ** 3)
    umax = u_max_si / n ** 2
    eps = 0.01 * umax
    ax, ay, az = 60.0, 94.0, 123.0
    port, c2 = 74.0, math.cos(math.radians(30.0)) ** 2
    n_w = N * nx + (N - 1) * nu
    w = ca.SX.sym("w", n_w)
    p = ca.SX.sym("p", 8)
    z, u = stage_vars(w, nx, nu, N)
    f = sum(dt * (ca.sqrt(ca.dot(u[t], u[t]) + eps ** 2) - eps) for t in range(N - 1))
    g, lbg, ubg = [z[0] - p[0:6]], [0.0] * 6, [0.0] * 6
    eta = p[7]
    for t in range(N - 1):
        x, y, zz, vx, vy, vz = [z[t][i] for i in range(6)]
        F = ca.vertcat(vx, vy, vz, 3 * x + 2 * vy + eta * u[t][0], -2 * vx + eta * u[t][1], -zz + eta * u[t][2])
        g.append(z[t + 1] - z[t] - dt * F)
        lbg += [0.0] * 6
        ubg += [0.0] * 6
    for t in range(1, 91):
        g.append(1 - (z[t][0] / ax) ** 2 - (z[t][1] / ay) ** 2 - (z[t][2] / az) ** 2)
        lbg.append(-ca.inf)
        ubg.append(0.0)
    for t in range(91, 100):
        d = ca.vertcat(z[t][0], z[t][1] - port, z[t][2])
        g.append(c2 * ca.dot(d, d) - d[1] ** 2)
        g.append(-d[1])
        lbg += [-ca.inf, -ca.inf]
        ubg += [0.0, 0.0]
    g.append(z[N - 1] - ca.vertcat(0.0, port + p[6], 0.0, 0.0, 0.0, 0.0))
    lbg += [0.0] * 6
    ubg += [0.0] * 6
    lbx, ubx = [], []
    for t in range(N):
        lbx += [-ca.inf] * 6
        ubx += [ca.inf] * 6
        if t < N - 1:
            lbx += [-umax] * 3
            ubx += [umax] * 3

    def cold(theta):
        # Coasting: the natural motion's Euler rollout from z_init, thrust zero.
        zt, w0 = list(theta[0:6]), []
        for t in range(N):
            w0 += zt
            if t < N - 1:
                w0 += [0.0, 0.0, 0.0]
                x, y, zz, vx, vy, vz = zt
                dz = [vx, vy, vz, 3 * x + 2 * vy, -2 * vx, -zz]
                zt = [a + dt * b for a, b in zip(zt, dz)]
        return w0

    return dict(w=w, p=p, f=f, g=ca.vertcat(*g), lbg=lbg, ubg=ubg, lbx=lbx, ubx=ubx, cold=cold, n_theta=8)


def make(name, inst):
    """The problem of an instance file, with its settings (SPEC section 5)."""
    if name == "rover":
        return rover(inst.get("r_dist", 0.075))
    if name == "rendezvous":
        return rendezvous(inst.get("u_max", 1e-4))
    return pdg()


def build_solver(problem, warm):
    ipopt = {"tol": 1e-8, "max_iter": 3000, "linear_solver": "mumps", "print_level": 0, "sb": "yes"}
    if warm:
        ipopt.update({
            "warm_start_init_point": "yes", "warm_start_bound_push": 1e-9, "warm_start_bound_frac": 1e-9,
            "warm_start_slack_bound_push": 1e-9, "warm_start_slack_bound_frac": 1e-9,
            "warm_start_mult_bound_push": 1e-9, "mu_init": 1e-6,
        })
    nlp = {"x": problem["w"], "p": problem["p"], "f": problem["f"], "g": problem["g"]}
    return ca.nlpsol("solver", "ipopt", nlp, {"ipopt": ipopt, "print_time": False, "record_time": True, "expand": True})


def files_of(paths):
    out = []
    for p in paths:
        out += sorted(glob.glob(os.path.join(p, "*.json"))) if os.path.isdir(p) else [p]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("paths", nargs="+", help="instance files or directories of them")
    ap.add_argument("--warm-dir", help="directory of warm-start solution files named like the instances")
    ap.add_argument("--out", help="also write the JSON lines here")
    args = ap.parse_args()
    problems, solvers = {}, {}
    out = open(args.out, "w") if args.out else None
    for path in files_of(args.paths):
        inst = json.load(open(path))
        name = inst["problem"]
        key = (name, inst.get("r_dist", 0.075), inst.get("u_max", 1e-4))
        if key not in problems:
            problems[key] = make(name, inst)
        prob = problems[key]
        warm = None
        if args.warm_dir:
            warm = json.load(open(os.path.join(args.warm_dir, os.path.basename(path))))
        skey = (key, warm is not None)
        if skey not in solvers:
            solvers[skey] = build_solver(prob, warm is not None)
        solver = solvers[skey]
        theta = inst["theta"]
        kw = dict(p=theta, lbx=prob["lbx"], ubx=prob["ubx"], lbg=prob["lbg"], ubg=prob["ubg"])
        if warm is None:
            kw["x0"] = prob["cold"](theta)
        else:
            kw["x0"], kw["lam_g0"], kw["lam_x0"] = warm["w"], warm["lambda"], warm["nu"]
        sol = solver(**kw)
        st = solver.stats()
        rec = {
            "file": os.path.basename(path), "problem": name, "status": st["return_status"],
            "cost": float(sol["f"]), "iterations": st["iter_count"], "solve_time_s": st["t_wall_total"],
        }
        line = json.dumps(rec)
        print(line, flush=True)
        if out:
            out.write(line + "\n")


if __name__ == "__main__":
    sys.exit(main())
