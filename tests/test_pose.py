import numpy as np

from jigless.pose import Pose, axis_angle_quat, quat_angle


def test_compose_inverse_is_identity():
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.normal(size=4)
        a = Pose.from_arrays(rng.normal(size=3), q)
        e = a @ a.inverse()
        assert np.allclose(e.p, 0, atol=1e-12)
        assert quat_angle(e.q, (1, 0, 0, 0)) < 1e-7


def test_matrix_round_trip_and_apply():
    a = Pose.from_arrays((0.1, -0.2, 0.3), axis_angle_quat((0, 0, 1), np.pi / 2))
    b = Pose.from_matrix(a.matrix())
    assert np.allclose(a.p, b.p) and quat_angle(a.q, b.q) < 1e-9
    assert np.allclose(a.apply([1.0, 0, 0]), [0.1, 0.8, 0.3])
