"""What the plant tests share: the UR home pose and the DH TCP poses (an independent
kinematic path)."""

import math

import numpy as np

from spherify import models

HOME = np.array([0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])
PANDA = models.PANDA
PANDA_DH = models.DHModel(PANDA)


def tcp_in_base(robot, q, tool_length):
    T = models.DHModel(robot).fk(q)
    return T @ np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, tool_length], [0, 0, 0, 1.0]])


def panda_tcp(q, length):
    T = np.eye(4)
    T[2, 3] = length
    return PANDA_DH.fk(q) @ T
