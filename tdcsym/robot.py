"""A serial robot as data (``Robot``): joints, link inertias, limits, friction, gravity, tool frame, ``q0``.

This module knows no SymPy and no CasADi: it describes a chain and validates it. ``tdcsym.kinematics`` turns
a ``Robot`` into dynamics (D, C, G, J, J̇, …) over any number type; ``tdcsym.terms`` derives and compiles them.

Conventions (those of URDF and Pinocchio). Joint i sits at ``origin`` (a rotation and a translation) in the frame
of its parent body; a revolute joint turns its child frame by q_i about ``axis`` (a unit vector in the joint
frame), a prismatic joint slides it by q_i along ``axis``. Each body's ``mass``, centre of mass ``com`` and
inertia tensor about the centre of mass ``inertia`` are in its joint's child frame. Fixed joints and every body
off the chain (a gripper's fingers, a second branch) are merged into the chain body that carries them, at their
neutral position (joint values 0), as Pinocchio's ``buildReducedModel`` does. The tool frame is given in the
frame of the last body.

Constructors: ``Robot.from_params(ArmParameters)`` (the paper's 3-link arm), ``Robot.from_urdf(path, base=,
tip=, q0=)`` (parsed with yourdfpy; meshes are never read), ``Robot.from_mjcf(path_or_xml, tip=, base=)`` (MuJoCo's
compiled model), ``Robot.from_dh(links, convention=)``; ``Robot.to_mjcf()`` writes any chain as MJCF. Every bad
description raises ``ValueError`` naming the link or joint.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from fractions import Fraction
from functools import lru_cache
from pathlib import Path

import numpy as np

from .chain import (
    _EYE,
    _ZERO,
    JOINT_TYPES,
    Body,
    Joint,
    Mat3,
    Vec,
    _compose,
    _default_q0,
    _rotation,
    _vec,
    existing_file,
)
from .params import ArmParameters

__all__ = ["Body", "DHLink", "Joint", "Robot", "JOINT_TYPES"]

@dataclass(frozen=True)
class Robot:
    """A serial chain: ``joints`` (base to tip), ``gravity`` (m/s², world frame), the tool frame in the last
    body's frame (``tool_rotation``, ``tool_translation``), the home configuration ``q0`` and a ``name``.
    ``params`` is set for the paper's arm (``from_params``): its exact trig-polynomial derivation applies."""

    name: str
    """The robot's name (labels caches, C exports, sweep rows)."""
    joints: tuple[Joint, ...]
    """The moving joints, base to tip."""
    q0: tuple[float, ...]
    """The start configuration, one value per joint (not part of the compiled code's key)."""
    gravity: Vec = (0.0, 0.0, -9.81)
    """Gravity in the world frame (m/s²)."""
    tool_rotation: Mat3 = _EYE
    """The tool frame's rotation in the last body's frame."""
    tool_translation: Vec = _ZERO
    """The tool point in the last body's frame (m)."""
    base_name: str = "base"
    """The chain's first link (from the URDF)."""
    tip_name: str = "tip"
    """The chain's last link."""
    params: ArmParameters | None = None
    """The paper's arm parameters, set by ``from_params``: its terms come from the exact derivation
    (``tdcsym.terms.derive_robot``), so a copy with ``params=None`` is another robot (the chain's route)."""

    def __hash__(self) -> int:
        # computed once: a robot keys the per-process caches of its compiled code, looked up on every run
        h = self.__dict__.get("_hash")
        if h is None:
            h = hash(tuple(getattr(self, f.name) for f in fields(self)))
            object.__setattr__(self, "_hash", h)
        return h

    def __getstate__(self) -> dict:
        # the hash of strings differs between processes: never pickled
        return {k: v for k, v in self.__dict__.items() if k != "_hash"}

    def __post_init__(self) -> None:
        object.__setattr__(self, "joints", tuple(self.joints))
        if not self.joints:
            raise ValueError(f"robot {self.name!r}: the chain from {self.base_name!r} to {self.tip_name!r} "
                             "has no moving joint")
        names = [j.name for j in self.joints]
        if len(set(names)) != len(names):
            raise ValueError(f"robot {self.name!r}: joint names repeat: {names}")
        q0 = np.asarray(self.q0, dtype=float).reshape(-1)
        if q0.shape != (self.n,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"robot {self.name!r}: q0 must be {self.n} finite numbers, got {self.q0!r}")
        for j, v in zip(self.joints, q0):
            if not j.lower <= v <= j.upper:
                raise ValueError(f"robot {self.name!r}: q0 of joint {j.name!r} = {v} is outside its limits "
                                 f"[{j.lower}, {j.upper}]")
        object.__setattr__(self, "q0", tuple(float(v) for v in q0))
        object.__setattr__(self, "gravity", _vec(self.gravity, f"robot {self.name!r}: gravity"))
        object.__setattr__(self, "tool_rotation", _rotation(self.tool_rotation, f"robot {self.name!r}: tool"))
        object.__setattr__(self, "tool_translation", _vec(self.tool_translation, f"robot {self.name!r}: tool"))
        if all(j.body.mass == 0 for j in self.joints):
            raise ValueError(f"robot {self.name!r}: every link is massless")

    @property
    def n(self) -> int:
        return len(self.joints)

    @property
    def tau_max(self) -> np.ndarray:
        """The torque (force) limits, one per joint (inf where none is given)."""
        return np.array([j.effort for j in self.joints])

    def key(self) -> str:
        """A stable text of everything that changes the dynamics and the generated code (keys caches): the chain
        and its term source (the paper's arm's parameters, for its exact derivation). Not ``q0``: the home
        configuration is where runs start, a runtime input of the generated code, so changing it recompiles
        nothing."""
        parts = [(f.name, getattr(self, f.name)) for f in fields(self) if f.name not in ("params", "q0")]
        if self.params is not None:
            parts.append(("exact derivation of", replace(self.params, q0=ArmParameters().q0).key()))
        return repr(parts)

    def digest(self) -> str:
        """SHA-256 of ``key()``: what identifies the robot's compiled code (``q0`` is not part of it)."""
        return hashlib.sha256(self.key().encode()).hexdigest()

    def with_q0(self, q0: Sequence[float]) -> Robot:
        """The same robot starting at ``q0`` (nothing recompiles: ``q0`` is not part of ``key()``).

        Args:
            q0: one value per joint (rad or m), within the limits.
        """
        return replace(self, q0=tuple(q0))

    def chain(self) -> str:
        """One line naming the chain: robot, joint count, first and last joint, base and tip link."""
        names = [j.name for j in self.joints]
        shown = ", ".join(names) if len(names) <= 3 else f"{names[0]}, …, {names[-1]}"
        return f"{self.name}: {self.n} joints ({shown}) from {self.base_name!r} to {self.tip_name!r}"

    def scaled(self, factor: float) -> Robot:
        """The same chain with every link's mass and inertia times ``factor`` (a nominal model with a
        relative mass error); its name says so. Built once per robot and factor (every model-based run asks)."""
        if not factor > 0:
            raise ValueError(f"mass scale factor must be > 0, got {factor!r}")
        return _scaled(self, factor)

    # --- constructors -----------------------------------------------------------------------------------

    @classmethod
    def from_params(cls, params: ArmParameters | None = None) -> Robot:
        """The paper's 3-link arm as a chain, the same as ``tdcsym.model``'s.

        Joint 1 about the vertical z axis at the base, link 1 a column of length l1, joints 2 and 3 pitch joints
        about
        −y (a positive angle raises the link), links 2 and 3 along their x axes, the tool at the end of link 3.

        Args:
            params: Table 1 (default) or other parameters, either mass model.

        Raises:
            TypeError: ``params`` is not an ``ArmParameters``.
        """
        p = params if params is not None else ArmParameters()
        if not isinstance(p, ArmParameters):
            raise TypeError(f"params must be an ArmParameters, got {type(p).__name__}")
        (m1, m2, m3), (l1, l2, l3) = p.masses, p.lengths

        def rod(m: float, length: float) -> float:
            """m l²/12 rounded once (from the decimals as written), so it reads back as that rational."""
            return float(Fraction(repr(float(m))) * Fraction(repr(float(length))) ** 2 / 12)

        if p.mass_model == "rod":
            bodies = [Body(m1, (0, 0, l1 / 2), np.diag([rod(m1, l1), rod(m1, l1), 0]), "link1"),
                      Body(m2, (l2 / 2, 0, 0), np.diag([0, rod(m2, l2), rod(m2, l2)]), "link2"),
                      Body(m3, (l3 / 2, 0, 0), np.diag([0, rod(m3, l3), rod(m3, l3)]), "link3")]
        else:  # point masses at the far ends: link 1's at the shoulder, on the joint-1 axis
            bodies = [Body(m1, (0, 0, l1), np.zeros((3, 3)), "link1"), Body(m2, (l2, 0, 0), np.zeros((3, 3)), "link2"),
                      Body(m3, (l3, 0, 0), np.zeros((3, 3)), "link3")]
        pitch = (0.0, -1.0, 0.0)
        friction = {"coulomb": p.coulomb, "viscous": p.viscous, "effort": p.tau_max}
        joints = (Joint("j1", "revolute", (0, 0, 1), bodies[0], **friction),
                  Joint("j2", "revolute", pitch, bodies[1], origin_translation=(0, 0, l1), **friction),
                  Joint("j3", "revolute", pitch, bodies[2], origin_translation=(l2, 0, 0), **friction))
        return cls(f"table1_{p.mass_model}", joints, p.q0, gravity=(0.0, 0.0, -p.gravity),
                   tool_translation=(l3, 0, 0), params=p)

    @classmethod
    def from_urdf(cls, path: str | Path, base: str | None = None, tip: str | None = None,
                  q0: Sequence[float] | None = None) -> Robot:
        """The chain of a URDF file (parsed with yourdfpy; meshes are never read), cached by the file's contents.

        Args:
            path: the URDF file.
            base: the chain's first link (default: the root link).
            tip: its last link (default: the unique last moving body, or the one link fixed below it, a tool
                flange);
                a chain that branches needs it.
            q0: the start configuration (default: the middle of each joint's limits, moved off 0 by 0.3 rad where
                the
                middle is 0, since a straight arm is singular).

        Raises:
            FileNotFoundError: no such file.
            ValueError: not a file, it does not parse, or the chain is ambiguous (the message says which).
        """
        from ._urdf import chain_from_urdf  # the reader loads yourdfpy: only when a URDF is read

        path = existing_file(path, "URDF")
        # the parsed chain is cached by the file's contents: a warm load skips importing the parser (0.6 s)
        from importlib.metadata import version

        from . import cache

        try:
            content = path.read_bytes()
        except OSError as err:
            raise ValueError(f"cannot read URDF {str(path)!r}: {err.strerror}") from None
        key = cache.digest(hashlib.sha256(content).hexdigest(), base, tip, None if q0 is None else
                           tuple(float(v) for v in q0), version("yourdfpy"), _CODE_HASH)
        return cache.cached("urdf", key, lambda: cls(**chain_from_urdf(path, base, tip, q0)), to_json, from_json)

    @classmethod
    def from_mjcf(cls, source: str | Path, tip: str | None = None, base: str | None = None) -> Robot:
        """The chain of a MuJoCo model — an MJCF file, MJCF text (a string starting with '<'), or any file MuJoCo
        loads (a URDF) — read from MuJoCo's own compiled model (``mujoco.MjModel``; ``tdcsym._mjcf`` says how
        its frames, armature, damping, frictionloss, ranges and actuator limits map). Needs ``tdcsym[mujoco]``.

        Args:
            source: the file, or MJCF text.
            tip: the chain's last body (default: the unique last moving body).
            base: its first body (default: the world).

        Raises:
            FileNotFoundError: no such file.
            ImportError: MuJoCo is not installed (one line naming the extra).
            ValueError: MuJoCo cannot compile it, the chain branches without ``tip``, a free or ball joint on the
                chain, a moving body without mass (the message says which).
        """
        from ._mjcf import chain_from_mjcf

        return cls(**chain_from_mjcf(source, base, tip))

    def to_mjcf(self, timestep: float | None = None, options: str = "", payload: bool = False) -> str:
        """This chain as MJCF text (``tdcsym._mjcf.mjcf_of``): every robot — the paper's arm, a URDF's, a DH
        table's — runs on MuJoCo. ``Robot.from_mjcf`` of it is this chain again.

        Args:
            timestep: the plant's step (s), with MuJoCo's RK4 integrator; None: MuJoCo's defaults.
            options: more ``<option>`` content, verbatim (e.g. ``<flag contact="disable"/>``).
            payload: weld a massless body at the tool point for a payload (``tdcsym._mjcf.PAYLOAD``).
        """
        from ._mjcf import mjcf_of

        return mjcf_of(self, timestep, options, payload)

    @classmethod
    def from_dh(cls, links: Sequence[DHLink], convention: str = "standard", name: str = "dh_robot",
                gravity: Sequence[float] = (0.0, 0.0, -9.81), q0: Sequence[float] | None = None) -> Robot:
        """A chain from Denavit–Hartenberg rows, each with its link's dynamics (as robotics-toolbox-python).

        Args:
            links: the rows (``DHLink``), base to tip.
            convention: ``"standard"`` (frame i = frame i−1 · Rz(θ) Tz(d) Tx(a) Rx(α); joint i moves about z_{i−1})
                or
                ``"modified"`` (Craig: Rx(α) Tx(a) Rz(θ) Tz(d); joint i moves about z_i).
            name: the robot's name.
            gravity: gravity in the base frame (m/s²).
            q0: the start configuration (default as ``from_urdf``).

        Raises:
            ValueError: an unknown convention, or a row that is not a ``DHLink``.
        """
        if convention not in ("standard", "modified"):
            raise ValueError(f"convention must be 'standard' or 'modified', got {convention!r}")
        links = list(links)
        if not links or not all(isinstance(row, DHLink) for row in links):
            raise ValueError("links must be a non-empty sequence of DHLink")
        joints = []
        before = (np.eye(3), np.zeros(3))  # link i−1's frame in the child frame of joint i−1
        for i, row in enumerate(links):
            joint = row.name or f"joint{i + 1}"
            # what turns or slides with q commutes with the row's own rotation and translation about z: those
            # go before the joint; Tz(d) (revolute), Tx(a), Rx(α) after it (standard) or partly before (modified)
            revolute = row.type == "revolute"
            pre = (_rz(row.offset if revolute else row.theta), np.array([0.0, 0.0, 0.0 if revolute else row.offset]))
            d_fixed = np.array([0.0, 0.0, row.d])
            if convention == "standard":  # frame i = frame i−1 · Rz(θ) Tz(d) Tx(a) Rx(α)
                origin = _compose(before, pre)
                link_in_joint = (_rx(row.alpha), d_fixed + np.array([row.a, 0.0, 0.0]))
            else:  # modified (Craig): frame i = frame i−1 · Rx(α) Tx(a) Rz(θ) Tz(d)
                origin = _compose(_compose(before, (_rx(row.alpha), np.array([row.a, 0.0, 0.0]))), pre)
                link_in_joint = (np.eye(3), d_fixed)
            before = link_in_joint
            body = Body(row.mass, row.com, row.inertia, joint).moved(*link_in_joint)
            joints.append(Joint(joint, row.type, (0, 0, 1), body, origin[0], origin[1], row.lower, row.upper,
                                row.effort, math.inf, row.coulomb, row.viscous, row.armature))
        tool = before
        if q0 is None:
            q0 = [_default_q0(j.lower, j.upper) for j in joints]
        return cls(name, tuple(joints), tuple(q0), gravity=tuple(gravity), tool_rotation=tool[0],
                   tool_translation=tool[1], base_name="base", tip_name=joints[-1].name)


@dataclass(frozen=True)
class DHLink:
    """One Denavit–Hartenberg row with its link's dynamics (com and inertia about the com, in link i's frame).
    For a revolute joint θ = q + ``offset`` and ``d`` is fixed (``theta`` must be 0); for a prismatic one
    d = q + ``offset`` and ``theta`` is fixed (``d`` must be 0)."""

    a: float = 0.0
    """The link length a (m)."""
    alpha: float = 0.0
    """The link twist α (rad)."""
    d: float = 0.0
    """The link offset d (m); 0 for a prismatic joint (d is its variable)."""
    theta: float = 0.0
    """The joint angle θ (rad); 0 for a revolute joint (θ is its variable)."""
    offset: float = 0.0
    """Added to the joint variable: θ = q + offset (revolute) or d = q + offset (prismatic)."""
    type: str = "revolute"
    """``"revolute"`` or ``"prismatic"``."""
    mass: float = 0.0
    """The link's mass (kg)."""
    com: Vec = _ZERO
    """Its centre of mass in link i's frame (m)."""
    inertia: Mat3 = ((0.0,) * 3,) * 3
    """Its inertia about the com in link i's frame (kg m²)."""
    lower: float = -math.inf
    """Lower joint limit (rad or m)."""
    upper: float = math.inf
    """Upper joint limit."""
    effort: float = math.inf
    """Torque or force limit."""
    coulomb: float = 0.0
    """Coulomb friction coefficient."""
    viscous: float = 0.0
    """Viscous friction coefficient."""
    armature: float = 0.0
    """Reflected rotor inertia."""
    name: str = ""
    """The joint's name (default ``"jointI"``)."""

    def __post_init__(self) -> None:
        label = f"DH row {self.name!r}" if self.name else "DH row"
        if self.type not in JOINT_TYPES:
            raise ValueError(f"{label}: type must be one of {JOINT_TYPES}, got {self.type!r}")
        for f in ("a", "alpha", "d", "theta", "offset"):
            v = getattr(self, f)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{label}: {f} must be a finite number, got {v!r}")
        if self.type == "prismatic" and self.d != 0:
            raise ValueError(f"{label}: a prismatic row's d is the joint variable; give its offset instead")
        if self.type == "revolute" and self.theta != 0:
            raise ValueError(f"{label}: a revolute row's theta is the joint variable; give its offset instead")


def _rz(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rx(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


@lru_cache(maxsize=64)
def _scaled(robot: Robot, factor: float) -> Robot:
    name = f"{robot.name}*{factor:g}"
    if robot.params is not None:  # the arm with scaled masses keeps its exact derivation
        arm = Robot.from_params(replace(robot.params, masses=tuple(m * factor for m in robot.params.masses)))
        return replace(arm, name=name, q0=robot.q0)
    joints = tuple(replace(j, body=Body(j.body.mass * factor, j.body.com, np.asarray(j.body.inertia) * factor,
                                        j.body.name)) for j in robot.joints)
    return replace(robot, name=name, joints=joints)


def as_robot(plant: ArmParameters | Robot | None) -> Robot:
    """The plant as a ``Robot``: a robot as it is, the paper's arm's parameters (None: Table 1) as
    ``Robot.from_params``, built once per parameters (every run of the arm asks for it; what the functions that
    once took either accept)."""
    return plant if isinstance(plant, Robot) else _arm(plant if plant is not None else ArmParameters())


@lru_cache(maxsize=16)
def _arm(params: ArmParameters) -> Robot:
    return Robot.from_params(params)


def to_json(robot: Robot) -> dict:
    """A robot as plain JSON data (numbers, strings, lists; no code)."""
    if robot.params is not None:
        raise ValueError("the paper's arm is described by its ArmParameters, not stored")
    out = {f.name: getattr(robot, f.name) for f in fields(robot) if f.name not in ("joints", "params")}
    out["joints"] = [{**{f.name: getattr(j, f.name) for f in fields(j) if f.name != "body"},
                      "body": {f.name: getattr(j.body, f.name) for f in fields(j.body)}} for j in robot.joints]
    return out


def from_json(data: dict) -> Robot:
    """The inverse of ``to_json``: every value goes through the constructors' validation again.

    Args:
        data: what ``to_json`` wrote.
    """
    joints = tuple(Joint(**{**j, "body": Body(**j["body"])}) for j in data["joints"])
    return Robot(**{**data, "joints": joints})


_CODE_HASH = hashlib.sha256(b"".join(Path(__file__).with_name(f).read_bytes()
                                     for f in ("chain.py", "robot.py", "_urdf.py"))).hexdigest()[:16]
