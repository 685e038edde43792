"""MuJoCo's models as chains, and chains as MuJoCo's models (``Robot.from_mjcf``, ``Robot.to_mjcf``).

A chain is read from MuJoCo's own compiled model (``mujoco.MjModel``): no second XML parser, so whatever MuJoCo
makes of a file (defaults, ``inertiafromgeom``, a URDF it loads, ``<include>``) is what the chain is.

Frames. MuJoCo's body frame B sits at ``body_pos``/``body_quat`` in its parent at the reference configuration
(``qpos0``); a hinge turns B by q − ref about ``jnt_axis`` through the anchor ``jnt_pos`` (both in B), a slide moves
it by (q − ref)·axis. tdcsym's joint turns its child frame about an axis through the child frame's origin
(URDF's convention), so the chain's body frame F is B moved to the anchor: F = B·Trans(a), the joint's origin
T_P,B0·Trans(a)·Rot(axis, −ref), and everything given in B (the inertial frame, a child's frame, the tool) is
shifted by −a. Bodies without a joint are welded to their parent; bodies off the chain (fingers, a second arm
hanging from a moving body) are merged rigidly at the reference configuration. The dynamics of the chain are
MuJoCo's (``mj_fullM``, ``qfrc_bias``, ``mj_jac``) — the tests check it.

Maps: ``dof_armature`` → ``Joint.armature``, ``dof_damping`` → ``viscous``, ``dof_frictionloss`` → ``coulomb``
(MuJoCo's dry friction is a constraint, tdcsym's sign(q̇): equal where the joint slides), the joint range where
limited, the effort limit from the joint's ``actuatorfrcrange``, its actuators' ``forcerange`` or, for a motor
(gain 1, no bias), its gear × ``ctrlrange``; ``q0`` from the first keyframe, else the middle of the limits.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import replace
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from .chain import Body, Joint, _compose, _default_q0, existing_file, is_gripper

_HINGE, _SLIDE, _BALL, _FREE = 3, 2, 1, 0  # mujoco.mjtJoint
_KIND = {_HINGE: "revolute", _SLIDE: "prismatic"}


def mujoco_module() -> ModuleType:
    """``mujoco``, or a one-line error naming the extra that installs it. On a machine without a display MuJoCo's
    renderer is pointed at EGL (headless OpenGL) unless ``MUJOCO_GL`` says otherwise: MuJoCo picks it once, when
    it is first imported, and only a rendered frame (``simulator.cli.scene_frame``) needs it."""
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY") and "mujoco" not in sys.modules:
        os.environ["MUJOCO_GL"] = "egl"
    try:
        import mujoco
    except ImportError:
        raise ImportError("MuJoCo is not installed: pip install 'tdcsym[mujoco]' (or pip install mujoco)") from None
    return mujoco


def load_model(source: str | Path) -> Any:
    """``mujoco.MjModel`` of an MJCF (or URDF) file, or of MJCF text (a string starting with '<').

    Raises:
        FileNotFoundError: no such file.
        ValueError: MuJoCo cannot compile it (its message, one line).
    """
    mujoco = mujoco_module()
    text = isinstance(source, str) and source.lstrip().startswith("<")
    if not text:
        existing_file(source, "MJCF")
    try:
        return mujoco.MjModel.from_xml_string(source) if text else mujoco.MjModel.from_xml_path(str(source))
    except ValueError as err:
        where = "MJCF text" if text else f"MJCF {str(source)!r}"
        raise ValueError(f"{where}: MuJoCo cannot compile it: {' '.join(str(err).split())}") from None


def _quat(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _axis_rotation(u: np.ndarray, angle: float) -> np.ndarray:
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def chain_from_mjcf(source: str | Path, base: str | None, tip: str | None) -> dict:
    """The fields of the ``Robot`` of the chain base → tip of an MJCF model (``Robot.from_mjcf`` builds it)."""
    mujoco = mujoco_module()
    m = load_model(source)
    obj = mujoco.mjtObj
    names = [mujoco.mj_id2name(m, obj.mjOBJ_BODY, b) or f"body{b}" for b in range(m.nbody)]
    jnames = [mujoco.mj_id2name(m, obj.mjOBJ_JOINT, j) or f"joint{j}" for j in range(m.njnt)]
    model_name = bytes(m.names).split(b"\0")[0].decode() or "mjcf_robot"
    label = f"MJCF model {model_name!r}"
    parent = [int(p) for p in m.body_parentid]
    children: dict[int, list[int]] = {b: [] for b in range(m.nbody)}
    for b in range(1, m.nbody):
        children[parent[b]].append(b)

    def index(name: str, what: str) -> int:
        if name not in names:
            raise ValueError(f"{what} {name!r} is not a body of the {label} (bodies: {', '.join(names)})")
        return names.index(name)

    def joints_of(b: int) -> list[int]:
        return list(range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]))

    b0 = 0 if base is None else index(base, "base body")

    def arm_joints(b: int) -> list[int]:  # a gripper's own joints do not make its arm longer
        return [j for j in joints_of(b) if not is_gripper(jnames[j], names[b])]

    def moving_below(b: int) -> bool:
        return any(arm_joints(c) or moving_below(c) for c in children[b])

    tip_site = None
    if tip is None:
        leaves = []

        def walk(b: int) -> None:
            if arm_joints(b) and not moving_below(b):
                leaves.append(b)
            for c in children[b]:
                walk(c)

        for c in children[b0]:
            walk(c)
        if not leaves:
            raise ValueError(f"{label}: no moving joint below body {names[b0]!r}")
        if len(leaves) != 1:
            raise ValueError(f"{label}: the chain from {names[b0]!r} branches (moving leaves: "
                             f"{', '.join(names[b] for b in leaves)}); pass tip=BODY (--tip BODY)")
        tip_id = leaves[0]
    else:
        sites = [mujoco.mj_id2name(m, obj.mjOBJ_SITE, k) for k in range(m.nsite)]
        tip_site = sites.index(tip) if tip in sites and tip not in names else None
        tip_id = int(m.site_bodyid[tip_site]) if tip_site is not None else index(tip, "tip body (or site)")
    path = []
    b = tip_id
    while b != b0:
        if b == 0:
            raise ValueError(f"{label}: tip body {names[tip_id]!r} is not below base body {names[b0]!r}")
        path.append(b)
        b = parent[b]
    path.reverse()
    on_path = set(path)

    def body_frame(b: int) -> tuple[np.ndarray, np.ndarray]:
        return _quat(np.asarray(m.body_quat[b], dtype=float)), np.asarray(m.body_pos[b], dtype=float)

    def own(b: int) -> Body:
        R = _quat(np.asarray(m.body_iquat[b], dtype=float))
        return Body(float(m.body_mass[b]), np.zeros(3), np.diag(np.asarray(m.body_inertia[b], dtype=float)),
                    names[b]).moved(R, np.asarray(m.body_ipos[b], dtype=float))

    def rigid(b: int, frame: tuple) -> Body:
        """Body b and everything hanging from it off the chain, at the reference configuration, in ``frame``."""
        for j in joints_of(b):
            if m.jnt_type[j] in (_FREE, _BALL) and b not in on_path:
                raise ValueError(f"joint {jnames[j]!r}: a {'free' if m.jnt_type[j] == _FREE else 'ball'} joint "
                                 f"below the chain (body {names[b]!r}) cannot be held fixed")
        total = own(b).moved(*frame)
        for c in children[b]:
            if c not in on_path:
                total = total + rigid(c, _compose(frame, body_frame(c)))
        return total

    joints, pending = [], (np.eye(3), np.zeros(3))  # the chain's frame F → MuJoCo's frame of the current body
    for b in path:
        js = joints_of(b)
        frame = _compose(pending, body_frame(b))  # MuJoCo's B at reference, in the last chain frame F
        if not js:  # welded to its parent: its inertia joins the last chain body
            if joints:
                last = joints[-1]
                joints[-1] = replace(last, body=last.body + rigid(b, frame))
            pending = frame
            continue
        for k, j in enumerate(js):
            kind = int(m.jnt_type[j])
            if kind not in _KIND:
                raise ValueError(f"joint {jnames[j]!r} (body {names[b]!r}): a {'free' if kind == _FREE else 'ball'} "
                                 "joint cannot be part of a serial chain")
            u = np.asarray(m.jnt_axis[j], dtype=float)
            a = np.asarray(m.jnt_pos[j], dtype=float) if kind == _HINGE else np.zeros(3)
            ref = float(m.qpos0[m.jnt_qposadr[j]])
            R, p = _compose(frame, (np.eye(3), a))  # the anchor: F = B·Trans(a)
            if kind == _HINGE:
                R = R @ _axis_rotation(u, -ref)
            else:
                p = p - R @ u * ref
            last_of_body = k == len(js) - 1
            # a body with several joints: all but the last move a massless frame at the anchor of the next
            body = rigid(b, (np.eye(3), -a)) if last_of_body else Body(0.0, name=f"{names[b]}:{jnames[j]}")
            if last_of_body and body.mass == 0:
                raise ValueError(f"body {names[b]!r} (moved by joint {jnames[j]!r}) has no mass; every moving body "
                                 "of the chain needs one")
            dof = int(m.jnt_dofadr[j])
            lower, upper = (float(v) for v in m.jnt_range[j]) if m.jnt_limited[j] else (-math.inf, math.inf)
            joints.append(Joint(jnames[j], _KIND[kind], tuple(u), body, R, p, lower, upper, _effort(m, j),
                                math.inf, float(m.dof_frictionloss[dof]), float(m.dof_damping[dof]),
                                float(m.dof_armature[dof])))
            # MuJoCo applies a body's joints in turn, each about its anchor in the frame the last one moved: the
            # body's frame B, so far, is F·Trans(−a) — the next joint's anchor and axis are in it
            frame = (np.eye(3), -a)
        pending = (np.eye(3), -a)  # B in the last chain frame F
    if not joints:
        raise ValueError(f"{label}: no moving joint between {names[b0]!r} and {names[tip_id]!r}")
    q0 = None
    if m.nkey > 0:
        key = np.asarray(m.key_qpos[0], dtype=float)
        ids = [mujoco.mj_name2id(m, obj.mjOBJ_JOINT, jt.name) for jt in joints]
        q0 = [float(key[m.jnt_qposadr[i]]) for i in ids]
        if any(not jt.lower <= v <= jt.upper for jt, v in zip(joints, q0)):
            q0 = None
    if q0 is None:
        q0 = [_default_q0(jt.lower, jt.upper) for jt in joints]
    tool = pending  # the tip body's frame; a site named as the tip, or "tool" on the tip body, is the tool frame
    site = tip_site if tip_site is not None else next(
        (k for k in range(m.nsite) if m.site_bodyid[k] == tip_id and
         mujoco.mj_id2name(m, obj.mjOBJ_SITE, k) == "tool"), None)
    if site is not None:
        tool = _compose(pending, (_quat(np.asarray(m.site_quat[site], dtype=float)),
                                  np.asarray(m.site_pos[site], dtype=float)))
    return dict(name=model_name, joints=tuple(joints), q0=tuple(q0),
                gravity=tuple(float(g) for g in m.opt.gravity), tool_rotation=tool[0],
                tool_translation=tool[1], base_name=names[b0], tip_name=names[tip_id] if tip_site is None else
                mujoco.mj_id2name(m, obj.mjOBJ_SITE, tip_site))


def _effort(m, j: int) -> float:
    """The joint's force limit: its own ``actuatorfrcrange``, its actuators' ``forcerange`` or, for a motor,
    gear × ``ctrlrange`` (the smallest that applies; inf where none does)."""
    limits = []
    if m.jnt_actfrclimited[j]:
        limits.append(max(abs(float(v)) for v in m.jnt_actfrcrange[j]))
    for a in range(m.nu):
        if m.actuator_trntype[a] != 0 or m.actuator_trnid[a, 0] != j:  # mjTRN_JOINT on this joint
            continue
        gear = abs(float(m.actuator_gear[a, 0]))
        if m.actuator_forcelimited[a]:
            limits.append(max(abs(float(v)) for v in m.actuator_forcerange[a]))
        motor = m.actuator_gainprm[a, 0] == 1 and not np.any(m.actuator_biasprm[a, :3])
        if m.actuator_ctrllimited[a] and motor:
            limits.append(gear * max(abs(float(v)) for v in m.actuator_ctrlrange[a]))
    return min(limits) if limits else math.inf


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _wxyz(R: np.ndarray) -> np.ndarray:
    """A unit quaternion (w, x, y, z) of the rotation R (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    t = np.trace(R)
    if t > 0:
        s = 2 * math.sqrt(1 + t)
        q = [s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2 * math.sqrt(1 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0] * 4
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = s / 4
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    return q / np.linalg.norm(q)


PAYLOAD = "tdcsym_payload"
"""The body ``mjcf_of(payload=True)`` welds at the tool point: a point mass, its mass set per sample by the loop."""


def mjcf_of(robot: Any, timestep: float | None = None, options: str = "", payload: bool = False) -> str:
    """The MJCF text of a chain (``Robot.to_mjcf``): one body per joint at its origin, the joint at the body's
    origin (MuJoCo's anchor 0, reference 0), the inertial at the com with the full inertia, a capsule to the next
    frame to be seen (massless, no contact), a motor per joint
    (``ctrlrange`` ±effort where finite), a site ``tool`` at the tool frame, gravity; ``timestep`` and RK4 where
    given. MuJoCo requires every moving body's inertia to be positive: a body with a zero principal moment (the
    paper's slender rods, its point masses) gets ``boundinertia`` = 1e-12 kg m² (said in the file).

    Args:
        robot: the chain.
        timestep: the plant's step (s), with ``integrator="RK4"``; None: MuJoCo's defaults.
        options: more ``<option>`` attributes or children, verbatim (e.g. ``<flag contact="disable"/>``).
        payload: weld a body ``PAYLOAD`` at the tool point (mass 1e-9 kg until the loop sets it: a payload
            attached at a time, ``SimConfig.payload``).
    """
    lines = [f'<mujoco model="{robot.name}">', '  <compiler angle="radian" autolimits="true"/>']
    moments = [np.linalg.eigvalsh(np.asarray(j.body.inertia)) for j in robot.joints]
    if any(mu[0] <= 1e-12 for mu in moments):
        lines.append("  <!-- a zero principal moment: MuJoCo needs a positive inertia (bound 1e-12 kg m²) -->")
        lines[1] = '  <compiler angle="radian" autolimits="true" boundinertia="1e-12"/>'
    step = f' timestep="{timestep!r}" integrator="RK4"' if timestep is not None else ""
    lines.append(f'  <option gravity="{_fmt(robot.gravity)}"{step}>{options}</option>')
    lines.append("  <worldbody>")
    indent = "    "
    # the next frame each body carries: the next joint's origin, the tool after the last body
    ends = [j.origin_translation for j in robot.joints[1:]] + [robot.tool_translation]
    for j, end in zip(robot.joints, ends):
        lines.append(f'{indent}<body name="{j.body.name or j.name}" pos="{_fmt(j.origin_translation)}" '
                     f'quat="{_fmt(_wxyz(j.origin_rotation))}">')
        kind = "hinge" if j.type == "revolute" else "slide"
        attrs = [f'name="{j.name}"', f'type="{kind}"', f'axis="{_fmt(j.axis)}"']
        if math.isfinite(j.lower) or math.isfinite(j.upper):
            lo = j.lower if math.isfinite(j.lower) else -1e10
            hi = j.upper if math.isfinite(j.upper) else 1e10
            attrs.append(f'range="{lo!r} {hi!r}"')
        attrs += [f'armature="{j.armature!r}"', f'damping="{j.viscous!r}"', f'frictionloss="{j.coulomb!r}"']
        lines.append(f"{indent}  <joint {' '.join(attrs)}/>")
        I = np.asarray(j.body.inertia)
        lines.append(f'{indent}  <inertial pos="{_fmt(j.body.com)}" mass="{j.body.mass!r}" fullinertia="'
                     f'{_fmt([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>')
        if np.linalg.norm(end) > 1e-9:  # to be seen (a rendered frame): no mass, no contact
            lines.append(f'{indent}  <geom type="capsule" fromto="0 0 0 {_fmt(end)}" size="0.02" mass="0" '
                         'contype="0" conaffinity="0" group="1" rgba="0.6 0.6 0.7 1"/>')
        indent += "  "
    lines.append(f'{indent}<site name="tool" pos="{_fmt(robot.tool_translation)}" '
                 f'quat="{_fmt(_wxyz(robot.tool_rotation))}"/>')
    if payload:  # a point mass (the inertia MuJoCo's bound asks for, 1e-12 kg m², is no moment of it)
        lines.append(f'{indent}<body name="{PAYLOAD}" pos="{_fmt(robot.tool_translation)}"><inertial pos="0 0 0" '
                     'mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/></body>')
    for _ in robot.joints:
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines.append("  </worldbody>")
    lines.append("  <actuator>")
    for j in robot.joints:
        limit = f' ctrlrange="{-j.effort!r} {j.effort!r}"' if math.isfinite(j.effort) else ""
        lines.append(f'    <motor name="{j.name}" joint="{j.name}"{limit}/>')
    lines.append("  </actuator>")
    q0 = _fmt(robot.q0)
    lines.append(f'  <keyframe><key name="home" qpos="{q0}"/></keyframe>')
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"
