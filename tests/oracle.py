"""Pinocchio model of the same arm, built from ArmParameters only: the independent dynamics oracle."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from tdcsym import ArmParameters


def pinocchio_arm(params: ArmParameters):
    """(model, data, tip frame id): joint 1 about z, joints 2 and 3 about −y (positive angle raises)."""
    m1, m2, m3 = params.masses
    l1, l2, l3 = params.lengths
    model = pin.Model()
    model.gravity.linear = np.array([0.0, 0.0, -params.gravity])
    pitch = np.array([0.0, -1.0, 0.0])
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    j2 = model.addJoint(j1, pin.JointModelRevoluteUnaligned(pitch), pin.SE3(np.eye(3), np.array([0, 0, l1])), "j2")
    j3 = model.addJoint(j2, pin.JointModelRevoluteUnaligned(pitch), pin.SE3(np.eye(3), np.array([l2, 0, 0])), "j3")
    if params.mass_model == "rod":
        rod_x = lambda m, ln: np.diag([0.0, m * ln**2 / 12, m * ln**2 / 12])  # noqa: E731
        inertias = [
            pin.Inertia(m1, np.array([0, 0, l1 / 2]), np.diag([m1 * l1**2 / 12, m1 * l1**2 / 12, 0.0])),
            pin.Inertia(m2, np.array([l2 / 2, 0, 0]), rod_x(m2, l2)),
            pin.Inertia(m3, np.array([l3 / 2, 0, 0]), rod_x(m3, l3)),
        ]
    else:
        inertias = [
            pin.Inertia(m1, np.array([0, 0, l1]), np.zeros((3, 3))),  # at the shoulder, on the joint-1 axis
            pin.Inertia(m2, np.array([l2, 0, 0]), np.zeros((3, 3))),
            pin.Inertia(m3, np.array([l3, 0, 0]), np.zeros((3, 3))),
        ]
    # link 1 is carried by joint 1, whose frame sits at the base: the column rises from it to the shoulder
    for j, inertia in zip((j1, j2, j3), inertias):
        model.appendBodyToJoint(j, inertia, pin.SE3.Identity())
    tip = model.addFrame(pin.Frame("tip", j3, 0, pin.SE3(np.eye(3), np.array([l3, 0, 0])), pin.FrameType.OP_FRAME))
    return model, model.createData(), tip
