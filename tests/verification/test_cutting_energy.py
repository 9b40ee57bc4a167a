"""A cut's energy audit (summary.json; docs/cutting.md, "Energy of a cut").

The failure law's dissipated energy is checked for its scale against G_ft and G_mt by
test_fracture_energy.py, where the fibre bonds alone must dissipate G_ft times the
ligament. Here, in a cut: the fibre and matrix parts are the same sum over complementary
sets of bonds, so they add up to the total to round-off (one ply: no interlayer); the
bonds dissipate energy once they soften; and at 90 deg, where the layer is pressed and
sheared along the fibres rather than cut across them (docs/cutting.md, "Where the cut
layer goes"), the matrix bonds take most of it (measured 2.56 against 0.19 N mm in this
1 mm cut). The tool's work is the reported force over the travel; it is not an upper
bound of the dissipation, since the energy a crack releases when it runs unstably within
an increment is not in the relaxed states' forces (docs/cutting.md), so only its sign is
asserted. The work the tool does in its moves between increments (the contact potential
each move adds with the points held) is what the workpiece has taken in: the bonds cannot
dissipate more than that."""
import pytest

from perilam import config, job

pytestmark = [pytest.mark.slow]


CUT = dict(scenario="cutting", n=40, cut_length=1.0, fiber_angle_deg=90, output=dict(vtu=False, plots=False, progress=False))


@pytest.fixture(scope="module")
def default_cut() -> dict:
    """summary.json of the default schedule's cut (100 increments of 0.05 dx)."""
    return job.run(config.parse(CUT)).summary


def test_a_cut_dissipates_energy_in_its_bonds_and_the_parts_add_up(default_cut):
    s = default_cut
    D, fibre, matrix = s["dissipated_energy_Nmm"], s["dissipated_energy_fibre_Nmm"], s["dissipated_energy_matrix_Nmm"]
    assert s["equilibrium_met"] and s["broken_bonds"] > 0
    assert D > 0.0 and s["tool_work_Nmm"] > 0.0
    assert fibre + matrix == pytest.approx(D, rel=1e-12)
    assert matrix > fibre >= 0.0
    assert s["tool_increment_work_Nmm"] > D


def test_the_work_the_tool_puts_in_tends_to_the_relaxed_forces_work_as_the_increment_shrinks(default_cut):
    """A move of the tool by d with the points held stores contact energy ~ d^2 in the
    points at its faces, which the relaxation then releases; over the travel L the excess
    over the relaxed forces' work goes as N (L / N)^2 ~ 1 / N. Five times the increments
    (0.05 dx against 0.25 dx at n = 40, 90 deg, 1 mm) must take at least half of that
    excess away (measured: 4.7 times less, 15.8 against 74.8 N mm), and the work put in
    must bound what the bonds dissipate on both schedules."""
    excess = {}
    for f, s in ((None, default_cut), (0.25, job.run(config.parse({**CUT, "increment_dx": 0.25})).summary)):
        assert s["tool_increment_work_Nmm"] > s["dissipated_energy_Nmm"] > 0.0
        excess[f] = s["tool_increment_work_Nmm"] - s["tool_work_Nmm"]
    assert 0.0 < excess[None] < 0.5 * excess[0.25]
