"""The triggering laws, the view a UAV has of its packets and the scan of a user's law,
held to values worked out by hand from their definitions (eq. 4, eq. 5, Seyboth's
c0 + c1 exp(-rate t))."""
import math
import re
import sys
import warnings

import numpy as np
import pytest

from stcpf_drake.coordination.packet import LANDING
from stcpf_drake.coordination.triggers import (
    AsPrinted, ClosedForm, ExponentialThreshold, GroupThreshold, LawRow, RestartingClock,
    RowView, Seyboth, SeybothThreshold, check_law_class, import_law, law_parameters,
    march_bounded, scan, zeno_bound)

VIEW = RowView(1, 2.0)


@pytest.mark.parametrize("law, expected", [
    (RestartingClock(alpha=0.4, beta=0.6), lambda t, t_k: 0.4 / math.sqrt(2.0)
     * math.exp(-0.3 * (t - t_k))),
    (AsPrinted(alpha=0.4, beta=0.6), lambda t, t_k: 0.4 / math.sqrt(2.0) * math.exp(-0.3 * t)),
    (Seyboth(c0=0.1, c1=0.5, rate=0.2), lambda t, t_k: 0.1 + 0.5 * math.exp(-0.2 * t)),
], ids=["restarting_clock", "as_printed", "seyboth"])
def test_a_builtin_laws_threshold_and_its_closed_form_are_its_formula(law, expected):
    """threshold(t, t_k, view), on floats and on arrays, and the closed form the foresight
    marches on (`form`) give the law's formula after a broadcast at t_k = 1.5."""
    times = np.array([1.5, 2.0, 4.25, 9.0])
    want = np.array([expected(t, 1.5) for t in times])
    np.testing.assert_allclose(law.threshold(times, 1.5, VIEW), want, rtol=1e-14)
    form = ClosedForm(*law.form(1.5, VIEW))
    for t, value in zip(times, want):
        assert law.threshold(float(t), 1.5, VIEW) == pytest.approx(value, rel=1e-14)
        assert form(float(t)) == pytest.approx(value, rel=1e-14)


# Two neighbours: one heard from a packet sent and delivered at t = 0 (arrival 0), one
# never heard (count 0).
INBOX = np.array([[1.25, 0.0, 1.0, 0.0, 0.0],
                  [0.0, 0.0, 0.0, 0.0, 0.0]])


@pytest.mark.parametrize("own, a, b", [
    ((2.0, 1.5, 3.0), -0.25, 1.0),      # 2 (2 + t - 1.5) - (1.25 + t) - 0
    ((0.0, 0.0, 0.0), -1.25, -1.0),     # no packet of its own yet: 2 * 0 - (1.25 + t)
], ids=["sent", "not_sent"])
def test_the_disagreement_a_uav_sees_is_l_ii_its_estimate_less_its_neighbours(own, a, b):
    """z_i(t) = l_ii gamma-hat_i(t) - sum_j gamma-hat_j(t) (eq. 4 on an unweighted graph),
    gamma-hat = gamma(t_k) + (t - t_k) from a packet received, 0 before the first."""
    view = RowView(1, 2.0, own=np.array(own), inbox=INBOX)
    assert view.disagreement_affine() == pytest.approx((a, b), abs=1e-15)
    assert view.disagreement(3.0) == pytest.approx(a + 3.0 * b, abs=1e-15)
    assert view.disagreement_rate() == b
    np.testing.assert_allclose(view.neighbour_estimates(3.0), [4.25, 0.0])
    assert view.estimate(3.0) == (2.0 + 3.0 - 1.5 if own[2] else 0.0)


def _constant(c):
    return lambda s: c


@pytest.mark.parametrize("c", [0.5, 2.5])
def test_a_scan_lands_just_past_the_crossing(c):
    """|e_i| = s (e_i(0) = 0, mu_i = -1) meets a constant threshold c at s = c: the scan
    brackets it, bisects it to round-off and lands LANDING max(1, s) past it."""
    found, crossed = scan(_constant(c), 0.03, 0.0, 0.0, 0.0, -1.0, 0.0, 10.0, 10_000)
    assert crossed
    assert found == pytest.approx(c + LANDING * max(1.0, c), abs=4e-15)


@pytest.mark.parametrize("start", [0.6, 3.0])
def test_a_scan_that_starts_past_the_threshold_lands_at_once(start):
    """Where |e_i| is above the threshold already, the crossing is where the scan starts."""
    found, crossed = scan(_constant(0.5), 0.03, start, 0.0, 0.0, -1.0, 0.0, 10.0, 10_000)
    assert crossed and found == start + LANDING * max(1.0, start)


def test_the_estimates_of_a_packet_grow_at_rate_one_from_its_time_stamp():
    """gamma-hat(t) = gamma(t_k) + (t - t_k) from the one packet sent (count 1), 0 before
    any; over an array of times, one row per neighbour."""
    view = RowView(1, 1.0, own=np.array([2.0, 1.5, 1.0]),
                   inbox=np.array([[1.25, 0.5, 2.0, 0.75, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0]]))
    times = np.array([0.0, 1.0, 4.0])
    np.testing.assert_allclose(view.estimate(times), 2.0 + times - 1.5)
    np.testing.assert_allclose(view.neighbour_estimates(times),
                               [1.25 + times - 0.5, np.zeros(3)])
    silent = RowView(2, 1.0)
    assert silent.estimate(0.0) == 0.0
    np.testing.assert_array_equal(silent.estimate(times), np.zeros(3))


def test_a_seyboth_threshold_of_a_group_is_its_formula_on_every_row():
    """SeybothThreshold binds c0 + c1 exp(-decay t) to the rows of a group, whatever l_ii."""
    group = SeybothThreshold(0.1, 0.5, 0.2, l_ii=(1.0, 3.0))
    times = np.array([[0.0], [2.5]])
    np.testing.assert_allclose(group(times, 0.0), 0.1 + 0.5 * np.exp(-0.2 * times)
                               * np.ones((1, 2)), rtol=1e-14)
    assert group.name == "seyboth" and list(group.degrees) == [1.0, 3.0]


class _ArrayLaw:
    """uav + l_ii min(5, 1 / (t - t_k)), on arrays; it counts its calls and warns."""

    def __init__(self):
        self.calls = 0

    def threshold(self, t, t_k, view):
        self.calls += 1
        warnings.warn("the law's own warning", UserWarning)
        return view.uav + view.degree * np.minimum(5.0, 1.0 / (t - t_k))


def test_a_group_asks_a_law_of_arrays_once_for_every_row_and_time():
    """t, t_k and the rows broadcast together ((3, 1) with 2 rows), the law is called once
    with the rows' UAVs and degrees, its division by zero at t = t_k is silent (the
    law's own warning is not) and the thresholds are floats, as worked by hand."""
    law = _ArrayLaw()
    group = GroupThreshold(law, (1.0, 3.0), uavs=(2, 5))
    with pytest.warns(UserWarning) as record:
        value = group(4.0, np.array([[4.0], [3.5], [2.0]]))
    assert law.calls == 1 and [w.category for w in record] == [UserWarning]
    assert value.dtype == np.float64
    np.testing.assert_array_equal(value, [[2.0 + 5.0, 5.0 + 15.0], [2.0 + 2.0, 5.0 + 6.0],
                                          [2.0 + 0.5, 5.0 + 1.5]])


class _Two:
    def threshold(self, t, t_k, view):
        return 2


def test_a_law_that_gives_an_int_gives_float_thresholds():
    """A threshold of 2 (an int) is 2.0 for every row and time, as the element path's."""
    value = GroupThreshold(_Two(), (1.0, 3.0))(np.array([0.0, 1.0]), 0.0, np.array([0, 1]))
    assert value.dtype == np.float64 and list(value) == [2.0, 2.0]


class _FloatLaw:
    """uav + l_ii exp(-(t - t_k)), of floats (math.exp): a group calls it element by
    element."""

    def threshold(self, t, t_k, view):
        return view.uav + view.degree * math.exp(-(t - t_k))


def test_a_group_numbers_its_rows_uavs_from_1_and_names_a_law_by_its_path():
    """Without `uavs` a group's rows are UAVs 1, 2, ...: the element path hands each row's
    view its UAV and degree; a law without a `name` is named by its import path."""
    group = GroupThreshold(_FloatLaw(), (1.0, 3.0))
    assert group.uavs == [1, 2] and group.name == f"{__name__}:_FloatLaw"
    np.testing.assert_allclose(group(np.array([0.5, 2.0]), 0.5, np.array([0, 1])),
                               [1.0 + 1.0, 2.0 + 3.0 * math.exp(-1.5)], rtol=1e-15)


@pytest.mark.parametrize("group", [
    ExponentialThreshold(0.4, 0.6, (1.0, 2.0, 3.0), restarting=True),
    ExponentialThreshold(0.4, 0.6, (1.0, 2.0, 3.0), restarting=False),
    SeybothThreshold(0.1, 0.5, 0.2, l_ii=(1.0, 2.0, 3.0)),
], ids=["restarting_clock", "as_printed", "seyboth"])
def test_a_built_in_laws_row_forms_are_its_forms_row_by_row(group):
    """A built-in law's `closed_form(degrees)` (`row_forms`, five arrays a team's compiled
    foresight reads) gives, at any t_k, each row's (c0, A, c, o) of `form(t_k, row)`."""
    assert group.row_forms() is not None and all(len(f) == 3 for f in group.row_forms())
    t_k, rows = np.array([0.0, 1.5, 4.0]), np.array([0, 2, 1])
    want = np.array([tuple(group.form(tk, row)) for tk, row in zip(t_k, rows)]).T
    np.testing.assert_allclose(np.array(group.forms(t_k, rows)), want, rtol=1e-15)


class _FormOnly:
    """0.2 + l_ii exp(-(t - t_k)) with its form, but no closed_form of the degrees."""

    def threshold(self, t, t_k, view):
        return 0.2 + view.degree * np.exp(-(np.asarray(t) - t_k))

    def form(self, t_k, view):
        return 0.2, view.degree, 1.0, t_k


def test_the_forms_of_a_law_without_closed_form_are_its_rows_forms():
    """Row by row from `form(t_k, view)`: (c0, A, c, o) of each row at its own t_k; no
    rows give four empty arrays."""
    group = GroupThreshold(_FormOnly(), (1.0, 3.0))
    got = group.forms(np.array([0.5, 2.0]), np.array([1, 0]))
    want = ([0.2, 0.2], [3.0, 1.0], [1.0, 1.0], [0.5, 2.0])
    assert len(got) == 4
    for g, w in zip(got, want):
        np.testing.assert_array_equal(g, w)
    empty = group.forms(np.zeros(0), np.zeros(0, dtype=int))
    assert len(empty) == 4 and all(f.shape == (0,) for f in empty)


class _Dip:
    """1 but for 0.1 on (0.2, 0.3]: a crossing of |e_i| = 0.5 narrower than 0.5 s."""

    def threshold(self, t, t_k, view):
        return 0.1 if 0.2 < t <= 0.3 else 1.0


class _CoarseDip(_Dip):
    scan_step = 0.5


def test_a_laws_scan_step_is_the_step_its_scan_takes():
    """The dip is found at its start, 0.2, by the scan at SCAN_STEP, and missed between
    the grid points 0 and 0.5 by a law whose scan_step is 0.5 (its documented limit)."""
    view = RowView(1, 1.0)
    found, crossed = LawRow(_Dip(), "dip", 0.0, view).march(0.0, 0.0, 0.5, 0.0, 0.0, 2.0)
    assert crossed and found == pytest.approx(0.2 + LANDING, abs=1e-15)
    assert LawRow(_CoarseDip(), "dip", 0.0, view).march(0.0, 0.0, 0.5, 0.0, 0.0, 2.0) \
        == (math.inf, True)


class _One:
    def threshold(self, t, t_k, view):
        return 1.0


class _OneBounded(_One):
    def min_rate(self, t_k, view):
        return 0.0


class _Rising(_One):
    def min_rate(self, t_k, view):
        return 0.3


class _Falling(_One):
    def min_rate(self, t_k, view):
        return -0.5


def test_a_laws_search_takes_the_steps_it_is_given():
    """|e_i| = s under a threshold of 1: the bounded search's first step goes to s = 1
    (not yet crossed after one step), the scan's at 0.5 reaches 1.5 in three."""
    view = RowView(1, 1.0)
    bounded = LawRow(_OneBounded(), "one", 0.0, view)
    assert bounded.march(0.0, 0.0, 0.0, -1.0, 0.0, 10.0, steps=1) == (1.0, False)
    scanned = LawRow(_CoarseDip(), "dip", 0.0, view)
    assert scanned.march(0.0, 0.0, 0.5, 0.0, 0.0, 10.0, steps=3) == (1.5, False)


@pytest.mark.parametrize("law, bound", [(_One(), None), (_OneBounded(), 0.0), (_Rising(), 0.0),
                                        (_Falling(), -0.5)])
def test_a_laws_rate_bound_is_its_min_rate_capped_at_zero(law, bound):
    """min_rate as the law gives it, or 0 for a positive one; None without one."""
    assert LawRow(law, "law", 0.0, RowView(1, 1.0)).min_rate == bound


class _Ramp:
    """0.5, rising at 10 from t = 1: |e_i| = s crosses it once, at 0.5, before 1."""

    def threshold(self, t, t_k, view):
        return 0.5 + 10.0 * max(0.0, t - 1.0)


def test_a_law_rows_crossing_is_bisected_to_round_off():
    """Found from t = 0.8 (|e_i| = s, e_i(0.8) = 0.8): within 4e-16 past the crossing at
    0.5, where the witness is <= 0; from the dip's last instant 0.3 (w > 0 just after it),
    its start 0.2."""
    found = LawRow(_Ramp(), "ramp", 0.0, RowView(1, 1.0)).crossing(0.8, 0.0, 0.8, -1.0, 0.0)
    assert 0.5 <= found <= 0.5 + 4e-16
    found = LawRow(_Dip(), "dip", 0.0, RowView(1, 1.0)).crossing(0.3, 0.0, 0.5, 0.0, 0.0)
    assert 0.2 < found <= 0.2 + 4e-16


def _at(c):
    return lambda s: c


@pytest.mark.parametrize("sign", [-1.0, 1.0])
@pytest.mark.parametrize("steps, want", [(2, (4.5, False)), (3, (4.5 + 4.5 * LANDING, True))])
def test_an_exact_bound_steps_to_e_is_zero_then_to_the_crossing(sign, steps, want):
    """e_i = -/+(1 - s / 2) under a constant 1.25 (min_rate 0, exact): the first step goes
    to e_i = 0 at s = 2, the second to the crossing at 4.5, where the third lands."""
    assert march_bounded(_at(1.25), 0.0, 0.0, 0.0, sign, 0.5 * sign, 0.0, 10.0, steps) == want


@pytest.mark.parametrize("steps, want", [(1, (0.5, False)), (2, (0.5 + LANDING, True))])
def test_an_exact_quadratic_bound_is_one_newton_step(steps, want):
    """|e_i| = s^2 (b = -2) under a constant 0.25: the bound w - Q h^2 is exact, its root
    h = 0.5 is the crossing."""
    assert march_bounded(_at(0.25), 0.0, 0.0, 0.0, 0.0, 0.0, -2.0, 10.0, steps) == want


def test_a_bounded_search_that_can_never_cross_ends():
    """|e_i| = 0.5 constant under 1 + s (min_rate 0): w never falls, (inf, True)."""
    assert march_bounded(lambda s: 1.0 + s, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 10.0, 5) \
        == (math.inf, True)


def test_the_zeno_bound_is_the_root_of_eq_14():
    """tau = a exp(-beta tau / 2), a = alpha / (mu_sup sqrt(l_ii)), mu_sup = sqrt(2 k M / n)
    + k alpha sqrt(l_ii): against Newton's method on it."""
    k, alpha, beta, l_ii, n, sup_v = 0.7, 0.4, 0.6, 3.0, 4, 2.5
    a = alpha / ((math.sqrt(2.0 * k * sup_v / n) + k * alpha * math.sqrt(l_ii))
                 * math.sqrt(l_ii))
    tau = 0.0
    for _ in range(50):
        g = math.exp(-0.5 * beta * tau)
        tau -= (tau - a * g) / (1.0 + 0.5 * beta * a * g)
    assert zeno_bound(k=k, alpha=alpha, beta=beta, l_ii=l_ii, n=n, sup_v=sup_v) \
        == pytest.approx(tau, rel=1e-14)


def _beside(tmp_path, monkeypatch):
    """A package pkg_beside (laws.py: Outer.Law) in a folder of its own, not yet imported."""
    (tmp_path / "pkg_beside").mkdir()
    (tmp_path / "pkg_beside" / "__init__.py").write_text("")
    (tmp_path / "pkg_beside" / "laws.py").write_text(
        "class Outer:\n    class Law:\n        def threshold(self, t, t_k, view):\n"
        "            return 1.0\n")
    monkeypatch.setattr(sys, "path", list(sys.path))
    for name in ("pkg_beside", "pkg_beside.laws"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    return tmp_path


def test_a_law_is_imported_from_a_package_in_a_folder_by_a_dotted_path(tmp_path, monkeypatch):
    """"pkg_beside.laws:Outer.Law": the package found in the folder given (not on the
    path), the attribute's parts looked up one by one."""
    folder = _beside(tmp_path, monkeypatch)
    law = import_law("pkg_beside.laws:Outer.Law", folders=[str(folder)])
    assert law.__qualname__ == "Outer.Law" and law.__module__ == "pkg_beside.laws"


def test_a_law_not_found_names_the_folders_searched(tmp_path, monkeypatch):
    """The message lists the folders given and the current directory."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", list(sys.path))
    where = f"on the Python path or in /nowhere, {tmp_path}"
    with pytest.raises(ValueError, match="no module named 'no_such_law' " + re.escape(where)):
        import_law("no_such_law:Law", folders=["/nowhere"])


@pytest.mark.parametrize("path, says", [
    ("stcpf_drake.coordination.triggers:", "expected an import path"),
    (":Seyboth", "expected an import path"),
    ("stcpf_drake.coordination:triggers:Seyboth",
     "module 'stcpf_drake.coordination' has no 'triggers:Seyboth'"),
])
def test_an_import_path_is_the_module_before_the_first_colon_and_a_class(path, says):
    """A path without a module or a class is refused as such; the module is what comes
    before the first colon."""
    with pytest.raises(ValueError, match=re.escape(says)):
        import_law(path)


def test_a_law_instance_is_not_a_law_class():
    """An instance given where the class is expected is named by its type."""
    assert check_law_class(Seyboth(0.1, 0.5, 0.2)) == ["it is a Seyboth, not a class"]
    assert check_law_class(Seyboth) == []


class _Keywords:
    def __init__(self, a, b=1.0, *rest, c, d=2.0, **more):
        pass


def test_a_law_constructors_parameters():
    """Required (a, c), optional (b, d) and **more; a class whose signature cannot be read
    (a built-in) takes any keyword."""
    assert law_parameters(_Keywords) == (["a", "c"], ["b", "d"], True)
    assert law_parameters(Seyboth) == (["c0", "c1", "rate"], [], False)
    assert law_parameters(dict) == ([], [], True)
