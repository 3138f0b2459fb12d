"""Six-degree-of-freedom rigid body kernels: attitude quaternion, Euler's equations, the state's rate.

The state ``body`` (``BODY_*`` layout, 16 floats): centre position [m] and velocity [m/s] relative to the
chaser in ECI axes (the frame of the net's nodes), the unit quaternion (w, x, y, z) rotating body axes to
ECI axes, the inertial angular velocity in body axes [rad/s], and the velocity change the contact forces
alone have given the centre [m/s] (integrated with the state so that ``target_delta_v`` excludes the
orbital drift).

Attitude kinematics ``q' = q (0, omega) / 2``; Euler's equations in principal axes
``J omega' = tau - omega x J omega``. The quaternion is integrated with the net's Runge-Kutta steps and
normalised after each step (its norm drifts by O(dt^5) per step otherwise); rotations always use the
normalised quaternion.
"""

import math

from sim.jit import njit

BODY_POS, BODY_VEL, BODY_QUAT, BODY_OMEGA, BODY_DV = 0, 3, 6, 10, 13
BODY_SIZE = 16


@njit(cache=True, error_model="numpy")
def rotation(q):
    """The matrix rotating body axes to ECI axes, of quaternion ``q`` (q[0..3] = w, x, y, z; need not be exactly
    unit: it is normalised here), as its 9 entries row by row. A caller rotating many vectors by one attitude
    builds it once (:func:`rotate`, :func:`rotate_back`; the same bits as :func:`to_world` and :func:`to_body`)."""
    w, a, b, c = q[0], q[1], q[2], q[3]
    s = 2.0 / (w * w + a * a + b * b + c * c)
    return (
        1.0 - s * (b * b + c * c), s * (a * b - w * c), s * (a * c + w * b),
        s * (a * b + w * c), 1.0 - s * (a * a + c * c), s * (b * c - w * a),
        s * (a * c - w * b), s * (b * c + w * a), 1.0 - s * (a * a + b * b),
    )


@njit(cache=True, error_model="numpy")
def rotate(r, x, y, z):
    """Body-axes vector (x, y, z) in ECI axes, by the :func:`rotation` ``r``."""
    return r[0] * x + r[1] * y + r[2] * z, r[3] * x + r[4] * y + r[5] * z, r[6] * x + r[7] * y + r[8] * z


@njit(cache=True, error_model="numpy")
def rotate_back(r, x, y, z):
    """ECI-axes vector (x, y, z) in body axes, by the transpose of the :func:`rotation` ``r``."""
    return r[0] * x + r[3] * y + r[6] * z, r[1] * x + r[4] * y + r[7] * z, r[2] * x + r[5] * y + r[8] * z


@njit(cache=True, error_model="numpy")
def to_world(q, x, y, z):
    """Rotate body-axes vector (x, y, z) to ECI axes with quaternion ``q`` (:func:`rotation`)."""
    return rotate(rotation(q), x, y, z)


@njit(cache=True, error_model="numpy")
def to_body(q, x, y, z):
    """Inverse of :func:`to_world`: ECI-axes vector to body axes."""
    return rotate_back(rotation(q), x, y, z)


@njit(cache=True, error_model="numpy")
def body_rate(body, force, torque, mass, inertia, acc_env, out):
    """Rate of the state ``body`` into ``out`` (``BODY_*``): ``force`` [N] and ``torque`` [N m] about the centre,
    ECI axes; ``mass`` [kg]; ``inertia`` principal moments [kg m^2]; ``acc_env`` the environment's relative
    acceleration of the centre [m/s^2]."""
    q = body[BODY_QUAT:BODY_QUAT + 4]
    wx, wy, wz = body[BODY_OMEGA], body[BODY_OMEGA + 1], body[BODY_OMEGA + 2]
    for k in range(3):
        out[BODY_POS + k] = body[BODY_VEL + k]
        out[BODY_VEL + k] = acc_env[k] + force[k] / mass
        out[BODY_DV + k] = force[k] / mass
    qw, qx, qy, qz = q[0], q[1], q[2], q[3]
    out[BODY_QUAT] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    out[BODY_QUAT + 1] = 0.5 * (qw * wx + qy * wz - qz * wy)
    out[BODY_QUAT + 2] = 0.5 * (qw * wy + qz * wx - qx * wz)
    out[BODY_QUAT + 3] = 0.5 * (qw * wz + qx * wy - qy * wx)
    tx, ty, tz = to_body(q, torque[0], torque[1], torque[2])
    j1, j2, j3 = inertia[0], inertia[1], inertia[2]
    out[BODY_OMEGA] = (tx - (j3 - j2) * wy * wz) / j1
    out[BODY_OMEGA + 1] = (ty - (j1 - j3) * wz * wx) / j2
    out[BODY_OMEGA + 2] = (tz - (j2 - j1) * wx * wy) / j3


@njit(cache=True, error_model="numpy")
def normalise_attitude(body):
    """Put the quaternion of ``body`` back on the unit sphere."""
    q = body[BODY_QUAT:BODY_QUAT + 4]
    inv = 1.0 / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for k in range(4):
        q[k] *= inv


@njit(cache=True, error_model="numpy")
def kinetic_energy(body, mass, inertia):
    """Translational (relative to the chaser) plus rotational kinetic energy [J]."""
    v2 = body[BODY_VEL] ** 2 + body[BODY_VEL + 1] ** 2 + body[BODY_VEL + 2] ** 2
    w = body[BODY_OMEGA:BODY_OMEGA + 3]
    return 0.5 * mass * v2 + 0.5 * (inertia[0] * w[0] ** 2 + inertia[1] * w[1] ** 2 + inertia[2] * w[2] ** 2)
