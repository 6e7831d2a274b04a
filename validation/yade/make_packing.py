# Yade radius-growth compaction of a box specimen, the usual way Yade users build JCFpm
# samples (TriaxialStressController with internalCompaction, frictionless), written as an
# `x y z r` file for both codes.
#
# Run headless: yade -n -j1 -x make_packing.py OUT.xyzr COUNT SEED [LX LY LZ]
# Radii uniform with Rmax/Rmin = 2 (makeCloud rRelFuzz = 1/3); compaction to an isotropic
# 10 kPa with a compaction modulus of 5 MPa (overlaps of about 4*sigma/E = 0.8% of R, as
# such packings have), until the unbalanced force is below 1e-3.
import sys

from yade import O, pack, utils
from yade.minieigenHP import Vector3
from yade.wrapper import *  # noqa: F401,F403

out, count, seed = sys.argv[-6], int(sys.argv[-5]), int(sys.argv[-4])
lx, ly, lz = (float(x) for x in sys.argv[-3:])
young, goal = 5e6, 1e4
O.materials.append(FrictMat(young=young, poisson=0.5, frictionAngle=0.0, density=3000,
                            label="grow"))
walls = utils.aabbWalls([(0, 0, 0), (lx, ly, lz)], thickness=0, material="grow")
O.bodies.append(walls)
sp = pack.SpherePack()
sp.makeCloud(Vector3(0, 0, 0), Vector3(lx, ly, lz), rMean=-1, rRelFuzz=1.0 / 3.0, num=count, seed=seed,
             porosity=0.7)
sp.toSimulation(material="grow")
triax = TriaxialStressController(maxMultiplier=1.0 + 2e4 / young,
                                 finalMaxMultiplier=1.0 + 2e3 / young, thickness=0,
                                 stressMask=7, internalCompaction=True,
                                 goal1=-goal, goal2=-goal, goal3=-goal)
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Box_Sphere_ScGeom()],
                    [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    triax,
    NewtonIntegrator(damping=0.2),
]
O.dt = 0.5 * utils.PWaveTimeStep()
for _ in range(400):
    O.run(1000, True)
    unb = utils.unbalancedForce()
    if unb < 1e-3 and abs(goal + triax.meanStress) / goal < 1e-3:
        break
spheres = [b for b in O.bodies if isinstance(b.shape, Sphere)]
tmp = out + ".tmp"
with open(tmp, "w") as f:
    f.write("# x y z r (m), Yade radius-growth packing, %d spheres, seed %d, porosity %.4f\n"
            % (len(spheres), seed, triax.porosity))
    for b in spheres:
        p = b.state.pos
        f.write("%r %r %r %r\n" % (p[0], p[1], p[2], b.shape.radius))
import os  # noqa: E402
os.replace(tmp, out)
print("PACKING_DONE", out, len(spheres), "porosity", triax.porosity, "iter", O.iter,
      "unbalanced", utils.unbalancedForce())
