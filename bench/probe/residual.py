"""Root residual (beyond the paper): the external force and torque on the root that the motion
needs beyond what gravity and the contacts can provide, per kg of avatar mass.

Inverse dynamics without contacts (``mj_inverse``) gives the wrench W the unactuated root would
need. Contacts may supply part of it: every geometric support contact closer than ``contact_tol``
(1 cm; bench.probe.contacts: sample points of the avatar's geoms near the floor or furniture,
from exact distances, not MuJoCo's narrow phase, so the figure is the same on every MuJoCo
release) can push along the surface normal inside a friction pyramid (mu = 0.8). The residual is
min over f >= 0 of |W - A f| (non-negative least squares; A maps edge forces to the wrench at
the root; torque rows in N m, lever 1 m). It is ~0 for a ballistic flight phase or a stance
whose centre of mass is supported, g = 9.81 N/kg for a body hovering in the air, and grows when
the avatar leans on nothing. Rigid-contact idealisation, no contact softness: a relative
plausibility measure (avatar vs user), like the residual forces of physics-based mocap work.

Velocities and accelerations: central finite differences of qpos on the configuration manifold
(``mj_differentiatePos``). Units: N/kg (= m/s^2) and N m/kg.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import nnls

from adapter.motion.skeleton import Motion
from bench.probe.contacts import GeometricContacts, pyramid_columns
from bench.probe.probe import Probe


@dataclass(frozen=True, eq=False)
class RootResidual:
    """``force`` (F,) |root residual force| / mass (N/kg), ``torque`` (F,) |torque| / mass
    (N m/kg) at each frame (first and last frame: 0, no central difference); ``mass`` kg."""

    force: np.ndarray
    torque: np.ndarray
    mass: float

    def summary(self) -> dict[str, float]:
        inner = slice(1, -1) if len(self.force) > 2 else slice(0, 0)
        f, t = self.force[inner], self.torque[inner]
        if f.size == 0:
            return {"root_force_median": 0.0, "root_force_p95": 0.0, "root_torque_median": 0.0}
        return {"root_force_median": float(np.median(f)),
                "root_force_p95": float(np.percentile(f, 95)),
                "root_torque_median": float(np.median(t))}


#: frames whose qpos and velocities are held at a time (a long clip in bounded memory)
BLOCK_FRAMES = 4096


def root_residual(probe: Probe, motion: Motion, contact_tol: float = 0.01,
                  mu: float = 0.8, block: int = BLOCK_FRAMES) -> RootResidual:
    """Root residual of ``motion`` in the probe's scene (see the module docstring).

    Frames are taken ``block`` at a time (with one frame of overlap each side for the central
    differences): the same per-frame arithmetic, the same numbers for any block size."""

    a = probe.avatar
    m_free = copy.copy(probe.model)  # inverse dynamics without contacts
    m_free.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    d_free = mujoco.MjData(m_free)
    m, d = probe.model, probe.data
    F, dt = len(motion), 1.0 / motion.fps
    root_body = int(a.body_ids[0])
    root_dof = int(m.jnt_dofadr[m.body_jntadr[root_body]])
    mass = float(m.body_mass[a.body_ids].sum())
    contacts = GeometricContacts(probe.exact_depth, a.floor_z)
    g0, g1 = int(a.geom_ids[0]), int(a.geom_ids[-1]) + 1  # contiguous (checked by the probe)
    force, torque = np.zeros(F), np.zeros(F)
    block = max(1, int(block))
    for s in range(1, F - 1, block):
        e = min(s + block, F - 1)  # frames s..e-1, with neighbours s-1 and e
        Q = a.qpos_of(motion.root_pos[s - 1:e + 1], motion.rotations[s - 1:e + 1])
        qpos = np.tile(d_free.qpos, (len(Q), 1))
        qpos[:, a.qpos_adr:a.qpos_adr + Q.shape[1]] = Q
        vhalf = np.zeros((len(Q) - 1, m.nv))  # velocity between frames t and t+1
        for t in range(len(Q) - 1):
            mujoco.mj_differentiatePos(m, vhalf[t], dt, qpos[t], qpos[t + 1])
        for t in range(1, len(Q) - 1):
            d_free.qpos[:] = qpos[t]
            d_free.qvel[:] = 0.5 * (vhalf[t - 1] + vhalf[t])
            d_free.qacc[:] = (vhalf[t] - vhalf[t - 1]) / dt
            mujoco.mj_inverse(m_free, d_free)
            r = d_free.qfrc_inverse[root_dof:root_dof + 6]
            R = d_free.xmat[root_body].reshape(3, 3)
            wrench = np.concatenate([r[:3], R @ r[3:]])  # rotational dofs are in the body frame
            d.qpos[:] = qpos[t]
            mujoco.mj_kinematics(m, d)
            pts, nrm = contacts.contacts(d.geom_xpos[g0:g1], d.geom_xmat[g0:g1], contact_tol)
            A = pyramid_columns(pts, nrm, d.xpos[root_body], mu)
            if A.shape[1]:
                f, _ = nnls(A, wrench)
                wrench = wrench - A @ f
            force[s + t - 1] = np.linalg.norm(wrench[:3]) / mass
            torque[s + t - 1] = np.linalg.norm(wrench[3:]) / mass
    return RootResidual(force, torque, mass)
