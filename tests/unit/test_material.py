import numpy as np
import pytest

from perilam.material import Isotropic, Lamina, rotated_stiffness


def test_t300_stiffness_matches_model_md():
    # MODEL.md: Q11 = 133 877, Q22 = 8 053, Q12 = 2 657, Q66 = 3 700 MPa
    Q11, Q22, Q12, Q66 = Lamina().Q()
    assert Q11 == pytest.approx(133_877, abs=1)
    assert Q22 == pytest.approx(8_053, abs=1)
    assert Q12 == pytest.approx(2_657, abs=1)
    assert Q66 == 3_700


def test_rotation_by_90_swaps_axes_and_keeps_invariants():
    Q = Lamina().Q()
    Q0, Q90 = rotated_stiffness(*Q, 0.0), rotated_stiffness(*Q, np.pi / 2)
    assert Q90[0, 0] == pytest.approx(Q0[1, 1])
    assert Q90[1, 1] == pytest.approx(Q0[0, 0])
    # U1-type invariant: Qb11 + Qb22 + 2 Qb12 is the same at every angle
    for phi in np.linspace(0, np.pi, 7):
        Qb = rotated_stiffness(*Q, phi)
        assert Qb[0, 0] + Qb[1, 1] + 2 * Qb[0, 1] == pytest.approx(Q0[0, 0] + Q0[1, 1] + 2 * Q0[0, 1])


def test_isotropic_is_rotation_invariant():
    Qb = [Isotropic(E=1000, nu=0.3).Qbar(p) for p in (0, 0.3, 1.1)]
    for Q in Qb[1:]:
        np.testing.assert_allclose(Q, Qb[0], atol=1e-9)
