"""URDF → ``Robot``: the chain from a base link to a tip link, parsed with yourdfpy (no meshes are read).

Without ``tip`` the chain ends at the one moving leaf, a gripper's or finger's joints skipped (by name), then at
the one tool link fixed below it. Fixed joints are merged into their parent body; every body off the chain or beyond
the tip (fingers, a second branch) is attached rigidly at its neutral position (joint values 0), its inertia merged
into the chain body that carries it — as Pinocchio's ``buildReducedModel`` does with those joints locked at 0.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .chain import Body, Joint, _compose, _default_q0

_MOVING = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic"}
_KNOWN = set(_MOVING) | {"fixed", "floating", "planar"}


class _Collect(logging.Handler):
    """The parser's error messages, kept (not printed): the first says what is wrong with a malformed file."""

    def __init__(self) -> None:
        super().__init__(logging.ERROR)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


def _load(path: Path):
    import yourdfpy

    log = logging.getLogger("yourdfpy")
    collect, level, propagate = _Collect(), log.level, log.propagate
    log.addHandler(collect)
    log.setLevel(logging.ERROR)
    log.propagate = False  # its "Using different parsing approach." lines are noise before our one-line error
    try:
        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, build_collision_scene_graph=False,
                                  load_meshes=False, load_collision_meshes=False)
    except Exception as err:  # yourdfpy raises lxml, KeyError, ValueError… on malformed files: one message
        why = collect.messages[0] if collect.messages else f"{type(err).__name__}: {err}"
        raise ValueError(f"cannot read URDF {str(path)!r}: {why}") from None
    finally:
        log.removeHandler(collect)
        log.setLevel(level)
        log.propagate = propagate
    return urdf.robot


def _frame(origin) -> tuple[np.ndarray, np.ndarray]:
    T = np.eye(4) if origin is None else np.asarray(origin, dtype=float)
    return T[:3, :3], T[:3, 3]




def _own_body(link) -> Body:
    """A link's inertial in its own frame (zero where it has none)."""
    inertial = link.inertial
    if inertial is None or inertial.mass is None:
        return Body(name=link.name)
    R, p = _frame(inertial.origin)
    I = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
    return Body(float(inertial.mass), np.zeros(3), I, link.name).moved(R, p)


def _gripper(joint) -> bool:
    """A gripper's or a finger's joint (by its name or its child link's): never taken as an arm joint by default
    (its bodies are merged at their neutral position, as every body beyond the tip)."""
    return bool(re.search("gripper|finger", f"{joint.name} {joint.child}", re.IGNORECASE))


def chain_from_urdf(path: Path, base: str | None, tip: str | None, q0: Sequence[float] | None) -> dict:
    """The fields of the ``Robot`` of the chain base → tip of the URDF at ``path`` (``Robot.from_urdf`` builds it)."""
    robot = _load(path)
    links = {link.name: link for link in robot.links}
    by_child = {}
    children: dict[str, list] = {name: [] for name in links}
    for j in robot.joints:
        if j.type not in _KNOWN:
            raise ValueError(f"joint {j.name!r}: unknown joint type {j.type!r}")
        if j.parent not in links or j.child not in links:
            raise ValueError(f"joint {j.name!r}: links {j.parent!r} → {j.child!r} are not both defined")
        by_child[j.child] = j
        children[j.parent].append(j)
    roots = [name for name in links if name not in by_child]
    if len(roots) != 1:
        raise ValueError(f"URDF {path.name}: expected one root link, found {roots}")
    base = roots[0] if base is None else base
    if base not in links:
        raise ValueError(f"base link {base!r} is not in {path.name} (links: {', '.join(links)})")

    def reject_free(name: str) -> None:
        for j in children[name]:
            if j.type in ("floating", "planar"):
                raise ValueError(f"joint {j.name!r}: a {j.type} joint cannot be part of a serial chain, nor be held "
                                 "fixed")
            reject_free(j.child)

    reject_free(base)

    def subtree_moving(name: str) -> bool:  # a gripper's own joints do not make its arm longer
        return any((j.type in _MOVING and not _gripper(j)) or subtree_moving(j.child) for j in children[name])

    if tip is None:
        leaves = []

        def walk(name: str, moved: bool) -> None:
            if moved and not subtree_moving(name):
                leaves.append(name)
                return
            for j in children[name]:
                walk(j.child, moved or j.type in _MOVING)

        walk(base, False)
        # a link fixed beside moving ones (a hand's TCP beside its fingers) is not where the chain ends
        leaves = [name for name in leaves if by_child.get(name) is None or by_child[name].type in _MOVING] or leaves
        if not leaves:  # e.g. a file cut before its first joint: nothing moves, nothing branches
            raise ValueError(f"URDF {path.name}: no moving joint below {base!r} (a truncated file, or fixed joints "
                             "only)")
        if len(leaves) != 1:
            raise ValueError(f"URDF {path.name}: the chain from {base!r} branches (moving leaves: "
                             f"{', '.join(leaves)}); pass tip=LINK (--tip LINK)")
        tip = leaves[0]
        fixed_leaves = []

        def below(name: str) -> None:
            rigid = [j for j in children[name] if j.type not in _MOVING]
            if not rigid:
                fixed_leaves.append(name)
            for j in rigid:
                below(j.child)

        below(tip)
        if len(fixed_leaves) == 1:  # one tool link fixed to the last body (e.g. a flange): the tool frame
            tip = fixed_leaves[0]
    if tip not in links:
        raise ValueError(f"tip link {tip!r} is not in {path.name} (links: {', '.join(links)})")
    path_joints = []
    name = tip
    while name != base:
        if name not in by_child:
            raise ValueError(f"tip link {tip!r} is not below base link {base!r} in {path.name}")
        path_joints.append(by_child[name])
        name = by_child[name].parent
    path_joints.reverse()
    on_path = {j.name for j in path_joints}
    for j in path_joints:
        if j.type in _MOVING and j.mimic is not None:
            raise ValueError(f"joint {j.name!r}: a mimic joint on the chain is not supported")

    def rigid(name: str, frame) -> Body:
        """Everything rigidly attached to link ``name`` (joints off the path at 0), in the frame ``frame`` of
        that link."""
        total = _own_body(links[name]).moved(*frame)
        for j in children[name]:
            if j.name in on_path and j.type in _MOVING:
                continue  # the next body of the chain
            total = total + rigid(j.child, _compose(frame, _frame(j.origin)))
        return total

    joints, pending = [], (np.eye(3), np.zeros(3))  # fixed transforms since the last moving joint
    for j in path_joints:
        if j.type not in _MOVING:
            pending = _compose(pending, _frame(j.origin))
            continue
        R, p = _compose(pending, _frame(j.origin))
        pending = (np.eye(3), np.zeros(3))
        limit, dyn = j.limit, j.dynamics
        bounded = j.type != "continuous" and limit is not None
        lower = float(limit.lower) if bounded and limit.lower is not None else -math.inf
        upper = float(limit.upper) if bounded and limit.upper is not None else math.inf
        effort = float(limit.effort) if limit is not None and limit.effort else math.inf
        velocity = float(limit.velocity) if limit is not None and limit.velocity else math.inf
        coulomb = float(dyn.friction or 0.0) if dyn is not None else 0.0
        viscous = float(dyn.damping or 0.0) if dyn is not None else 0.0
        axis = (1.0, 0.0, 0.0) if j.axis is None else tuple(float(a) for a in j.axis)  # URDF's default axis
        body = rigid(j.child, (np.eye(3), np.zeros(3)))
        if body.mass == 0:
            raise ValueError(f"link {j.child!r} (moved by joint {j.name!r}) has no <inertial> mass; every moving "
                             "body of the chain needs one")
        joints.append(Joint(j.name, _MOVING[j.type], axis, body, R, p, lower, upper, effort, velocity, coulomb,
                            viscous))
    if not joints:
        raise ValueError(f"URDF {path.name}: no moving joint between {base!r} and {tip!r}")
    if q0 is None:
        q0 = [_default_q0(jt.lower, jt.upper) for jt in joints]
    return dict(name=robot.name, joints=tuple(joints), q0=tuple(q0), tool_rotation=pending[0],
                tool_translation=pending[1], base_name=base, tip_name=tip)
