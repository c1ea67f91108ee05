"""Tests of the walk's bookkeeping outside the controller: the recorder's decimated log and
tick-time sample, and the fall monitor's contact test.

References: a plain list of rows decimated by the documented rule (keep every interval-th call;
when full drop every other row and double the interval), and MuJoCo's contact list read contact by
contact with the geoms' names and bodies.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim.recorder import WalkRecorder, _Decimated
from sim.walk import WalkParameters, WalkSimulation
from wbc_qp.walking import ControllerStatus


def _reference_rows(calls: int, capacity: int, interval: int) -> tuple[list[int], int]:
    """Indices of the calls kept by the rule of the docstring, and the final interval."""
    rows: list[int] = []
    for k in range(calls):
        if k % interval == 0:
            if len(rows) >= capacity:
                rows = rows[0 : 2 * (len(rows) // 2) : 2]
                interval *= 2
            rows.append(k)
    return rows, interval


@pytest.mark.parametrize(
    ("capacity", "allocated", "interval", "calls"),
    [(10, 3, 1, 57), (7, 100, 2, 200), (2, 1, 1, 9), (100, 5, 3, 1000), (64, 64, 1, 64)],
)
def test_decimated_log_keeps_the_documented_rows(capacity, allocated, interval, calls):
    """Growing from a small allocation and decimating at capacity keep exactly the rows of the
    reference rule, every column of a row written by one append."""
    cols = {"a": 1, "b": 3, "c": 2}
    log = _Decimated(cols, capacity, interval, allocated)
    for k in range(calls):
        if log.due():
            log.append([k, 10 * k, 10 * k + 1, 10 * k + 2, -k, -2.5 * k])
    kept, final_interval = _reference_rows(calls, capacity, interval)
    view = log.view()
    assert log.n == len(kept) and log.interval == final_interval
    k = np.array(kept, dtype=float)
    np.testing.assert_array_equal(view["a"][:, 0], k)
    np.testing.assert_array_equal(view["b"], np.stack([10 * k, 10 * k + 1, 10 * k + 2], axis=1))
    np.testing.assert_array_equal(view["c"], np.stack([-k, -2.5 * k], axis=1))


def test_recorder_tick_sample_and_log_are_decimated_by_the_rule():
    """The tick-time sample (a list) and the log follow the rule: the median and p90 of the
    kept tick times, and the log's time column, are the reference's."""
    sim = WalkSimulation(WalkParameters(steps=0, stop=False))
    rec = WalkRecorder(sim.plant, 10, 100, max_log_rows=5, max_tick_samples=16)
    st = ControllerStatus()
    times = [((7 * k) % 23) * 1000 + k for k in range(100)]
    for k, ns in enumerate(times):
        st.t = float(k)
        rec.tick(st, ns)
    kept, _ = _reference_rows(100, 16, 1)
    ref = np.array([times[k] for k in kept], dtype=float) / 1e3
    m = rec.metrics()
    assert m["ticks"] == 100 and len(kept) < 100
    assert m["tick_us_median"] == float(np.median(ref))
    assert m["tick_us_p90"] == float(np.percentile(ref, 90))
    rows, interval = _reference_rows(100, 5, 10)
    np.testing.assert_array_equal(rec.log()["t"][:, 0], np.array(rows, dtype=float))
    assert rec.log_interval == interval > 10


def _reference_bad_contacts(sim: WalkSimulation) -> list[str]:
    """Robot geoms other than the feet touching anything, or feet touching another robot part,
    read contact by contact from MuJoCo's list."""
    m, d = sim.model, sim.data
    feet = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{s}_foot") for s in ("left", "right")}
    bad = []
    for i in range(d.ncon):
        c = d.contact[i]
        g = (int(c.geom[0]), int(c.geom[1]))
        world = [m.geom_bodyid[x] == 0 for x in g]
        foot = [x in feet for x in g]
        allowed = any(foot) and all(f or w for f, w in zip(foot, world, strict=True))
        if not allowed:
            bad.append(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g[0]) or "")
    return bad


def test_monitor_contact_test_matches_the_contact_list():
    """A limp robot falls to the ground: at every physics step the monitor's fast contact test
    agrees with the contact list read contact by contact, before and after links touch."""
    sim = WalkSimulation(WalkParameters(steps=0, stop=False))
    m, d = sim.model, sim.data
    m.actuator_gainprm[:, 0] = 0.0  # no servo: the robot collapses
    m.actuator_biasprm[:, 1] = 0.0
    mon = sim.monitor
    seen = set()
    for _ in range(3000):
        mujoco.mj_step(m, d)
        ref = bool(_reference_bad_contacts(sim))
        assert mon._any_link_contact() == ref
        assert (mon._link_contact() is not None) == ref
        seen.add(ref)
    assert seen == {False, True}
