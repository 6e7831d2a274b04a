# Yade side of the Saxum/Yade cross-code check: one compression test of a bonded JCFpm
# specimen read from an `x y z r` file, with the settings of a JSON file (written by
# compare.py from the Saxum run it is compared with).
#
# Run headless: yade -n -j1 -x jcfpm_test.py CONFIG.json
#
# Model (Yade 2023.02a): spheres of JCFpmMat bonded at the first step within
# interactionDetectionFactor = gamma (then reset to 1 for new contacts), the JCFpm law
# (Law2_ScGeom_JCFpmPhys_JointedCohesiveFrictionalPM, neverErase = False), rigid box
# platens of a frictionless FrictMat with the rock's modulus (Ig2_Box_Sphere_ScGeom,
# Ip2_FrictMat_FrictMat_FrictPhys: kn = Y*R, Law2_ScGeom_FrictPhys_CundallStrack), Cundall
# local damping in NewtonIntegrator. Uniaxial: two platens along the axial axis moving at
# +-v. Triaxial: six box walls, lateral pairs servo-held at sigma3 by Yade's
# TriaxialStressController, after an isotropic stage at sigma3; then the axial pair at +-v.
#
# Writes curve.csv (step, time, platen strain, axial stress, lateral strains, cracks) and
# summary.json (peak, cracks at the peak, steps, wall time, steps per second) into
# config["out"]. Stress and strain: compression positive; stress = mean platen force over
# the initial lateral cross-section (uniaxial) or the current one (triaxial); strain from
# the platen separation.
import json
import math
import os
import sys
import time

import numpy as np
from yade import O, utils
from yade.wrapper import *  # noqa: F401,F403  (engine classes)

cfg = json.load(open(sys.argv[-1]))
out = cfg["out"]
os.makedirs(out, exist_ok=True)

Y, P = cfg["young"], cfg["stiffness_ratio"]
t_str, coh = cfg["tensile_strength"], cfg["cohesion"]
phi, phi_res = cfg["friction_deg"], cfg["residual_friction_deg"]
rho, gamma = cfg["density"], cfg["gamma"]
dt, lam, vel = cfg["dt"], cfg["damping"], cfg["velocity"]
axis = {"x": 0, "y": 1, "z": 2}[cfg.get("axis", "y")]
sigma3 = cfg.get("sigma3", 0.0)
post_peak = cfg.get("post_peak_fraction", 0.8)
max_strain = cfg.get("max_strain", 0.03)
every = cfg.get("record_every", 100)

data = np.loadtxt(cfg["packing"], comments="#", ndmin=2)
rock = O.materials.append(JCFpmMat(type=1, young=Y, poisson=P, frictionAngle=math.radians(phi),
                                   residualFrictionAngle=math.radians(phi_res),
                                   tensileStrength=t_str, cohesion=coh, density=rho,
                                   label="rock"))
platen = O.materials.append(FrictMat(young=Y, poisson=P, frictionAngle=0.0, density=rho,
                                     label="platen"))
ids = []
for x, y, z, r in data:
    ids.append(O.bodies.append(utils.sphere((x, y, z), r, material=rock)))
ids = np.array(ids)
pos0 = data[:, :3].copy()
rad = data[:, 3]
lo = (data[:, :3] - rad[:, None]).min(axis=0)
hi = (data[:, :3] + rad[:, None]).max(axis=0)
ext = hi - lo
ctr = 0.5 * (lo + hi)
thick = rad.max()
lat = [k for k in range(3) if k != axis]

walls = {}
if sigma3 > 0.0:
    tsc = TriaxialStressController(
        internalCompaction=False, stressMask=7, goal1=-sigma3, goal2=-sigma3, goal3=-sigma3,
        thickness=2 * thick, max_vel=cfg.get("servo_max_vel", 1.0), label="tsc")
    # Six box walls flush with the specimen faces (as utils.aabbWalls), ids in Yade's order.
    wids = []
    for k in range(3):
        for s in (-1, 1):
            c = ctr.copy()
            c[k] = (lo[k] - thick) if s < 0 else (hi[k] + thick)
            e = 1.5 * ext.copy() + 2 * thick
            e[k] = 2 * thick
            wids.append(O.bodies.append(utils.box(tuple(c), tuple(0.5 * e), fixed=True,
                                                  material=platen)))
    (tsc.wall_left_id, tsc.wall_right_id, tsc.wall_bottom_id, tsc.wall_top_id,
     tsc.wall_back_id, tsc.wall_front_id) = wids
    walls = {k: (wids[2 * k], wids[2 * k + 1]) for k in range(3)}
else:
    for s in (-1, 1):
        c = ctr.copy()
        c[axis] = (lo[axis] - thick) if s < 0 else (hi[axis] + thick)
        e = 4.0 * ext.copy()
        e[axis] = 2 * thick
        walls.setdefault(axis, [])
        walls[axis].append(O.bodies.append(utils.box(tuple(c), tuple(0.5 * e), fixed=True,
                                                     material=platen)))

law = Law2_ScGeom_JCFpmPhys_JointedCohesiveFrictionalPM(neverErase=False, label="law")
bo1 = Bo1_Sphere_Aabb(aabbEnlargeFactor=gamma, label="bo1")
ig2 = Ig2_Sphere_Sphere_ScGeom(interactionDetectionFactor=gamma, label="ig2")
engines = [
    ForceResetter(),
    InsertionSortCollider([bo1, Bo1_Box_Aabb()]),
    InteractionLoop(
        [ig2, Ig2_Box_Sphere_ScGeom()],
        [Ip2_JCFpmMat_JCFpmMat_JCFpmPhys(cohesiveTresholdIteration=1),
         Ip2_FrictMat_FrictMat_FrictPhys()],
        [law, Law2_ScGeom_FrictPhys_CundallStrack()]),
]
if sigma3 > 0.0:
    engines.append(tsc)
engines.append(NewtonIntegrator(damping=lam, gravity=(0, 0, 0)))
O.engines = engines
O.dt = dt

O.step()  # bonds at gamma
bo1.aabbEnlargeFactor = 1.0
ig2.interactionDetectionFactor = 1.0
bonds = sum(1 for i in O.interactions if i.isReal and isinstance(i.phys, JCFpmPhys)
            and i.phys.isCohesive)


def face(wid, k, s):
    return O.bodies[wid].state.pos[k] + (thick if s < 0 else -thick)


def lateral_strains():
    """Robust homogeneous lateral strain: -slope of u_k(x0_k), 3 passes dropping residuals
    above 5 x the median absolute residual (as Saxum's Controller::measure_particles)."""
    cur = np.array([O.bodies[int(i)].state.pos for i in ids])
    res = []
    for k in lat:
        x, u = pos0[:, k], cur[:, k] - pos0[:, k]
        keep = np.ones(len(x), bool)
        slope = float("nan")
        for p in range(3):
            A = np.vstack([x[keep], np.ones(keep.sum())]).T
            slope, icpt = np.linalg.lstsq(A, u[keep], rcond=None)[0]
            if p == 2:
                break
            r = np.abs(u - (icpt + slope * x))
            keep = r <= 5.0 * np.median(r)
        res.append(-slope)
    return res


rows = []
state = {"peak": 0.0, "peak_row": None, "phase": 0 if sigma3 > 0 else 1, "t_load": None,
         "step_load": 0, "L0": None}
wa, wb = walls[axis][0], walls[axis][1]


def axial():
    L = face(wb, axis, 1) - face(wa, axis, -1)
    # The spheres push the low platen towards -axis and the high one towards +axis.
    fa = -O.forces.f(wa)[axis]
    fb = O.forces.f(wb)[axis]
    if sigma3 > 0.0:
        area = 1.0
        for k in lat:
            area *= face(walls[k][1], k, 1) - face(walls[k][0], k, -1)
    else:
        area = ext[lat[0]] * ext[lat[1]]
    return L, 0.5 * (fa + fb) / area


def start_loading():
    state["phase"] = 1
    state["L0"] = face(wb, axis, 1) - face(wa, axis, -1)
    state["t_load"] = time.time()
    state["step_load"] = O.iter
    state["lat0"] = lateral_strains()
    state["pos_lat"] = None
    if sigma3 > 0.0:
        # Axial pair under strain control at +-v (TriaxialStressController's strain rate on
        # its current length); lateral pairs keep sigma3.
        tsc.stressMask = 7 & ~(1 << axis)
        rate = 2.0 * vel / state["L0"]
        setattr(tsc, "goal%d" % (axis + 1), -rate)
    else:
        O.bodies[wa].state.vel = tuple(vel if k == axis else 0.0 for k in range(3))
        O.bodies[wb].state.vel = tuple(-vel if k == axis else 0.0 for k in range(3))


def record():
    if state["phase"] == 0:
        # Isotropic stage: wait for sigma3 on every wall pair and a small unbalanced force.
        s = [tsc.stress(0)[0], tsc.stress(2)[1], tsc.stress(4)[2]]  # left, bottom, back
        unb = utils.unbalancedForce()
        if O.iter % (50 * every) == 0:
            print("consolidation", O.iter, s, unb, flush=True)
        if min(abs(x) for x in s) > 0.99 * sigma3 and max(abs(x) for x in s) < 1.01 * sigma3 \
                and unb < 0.01:
            start_loading()
        return
    L, sig = axial()
    eps = (state["L0"] - L) / state["L0"]
    el = lateral_strains()
    el = [a - b for a, b in zip(el, state["lat0"])]
    row = dict(step=O.iter, time=O.time, eps_axial=eps, sigma_axial=sig,
               eps_lat1=el[0], eps_lat2=el[1], tensile=law.nbTensCracks,
               shear=law.nbShearCracks, unbalanced=utils.unbalancedForce())
    rows.append(row)
    if len(rows) % 50 == 0:
        print("loading", O.iter, eps, sig, law.nbTensCracks, flush=True)
    if sig > state["peak"]:
        state["peak"] = sig
        state["peak_row"] = row
    if (sig < post_peak * state["peak"] and state["peak"] > 0) or eps > max_strain:
        O.pause()


O.engines = O.engines + [PyRunner(iterPeriod=every, command="record()", label="rec")]
if sigma3 <= 0.0:
    start_loading()
t0 = time.time()
O.run(cfg.get("max_steps", 5000000), True)
wall = time.time() - t0
load_wall = time.time() - state["t_load"]
steps_load = O.iter - state["step_load"]

keys = ["step", "time", "eps_axial", "sigma_axial", "eps_lat1", "eps_lat2", "tensile",
        "shear", "unbalanced"]
tmp = os.path.join(out, ".curve.csv.tmp")
with open(tmp, "w") as f:
    f.write(",".join(keys) + "\n")
    for r in rows:
        f.write(",".join(repr(r[k]) for k in keys) + "\n")
os.replace(tmp, os.path.join(out, "curve.csv"))
pk = state["peak_row"]
summary = dict(code="yade", version=O.version if hasattr(O, "version") else "",
               spheres=len(ids), bonds=bonds, gamma=gamma, dt=dt,
               peak=state["peak"], peak_step=pk["step"] - state["step_load"],
               tensile_at_peak=pk["tensile"], shear_at_peak=pk["shear"],
               tensile_end=law.nbTensCracks, shear_end=law.nbShearCracks,
               steps=steps_load, wall_s=load_wall, total_wall_s=wall,
               steps_per_s=steps_load / load_wall,
               particle_steps_per_s=steps_load * len(ids) / load_wall)
tmp = os.path.join(out, ".summary.json.tmp")
json.dump(summary, open(tmp, "w"), indent=1)
os.replace(tmp, os.path.join(out, "summary.json"))
print("YADE_DONE", json.dumps(summary))
