import numpy as np
import pytest

import magfree
from magfree.sim.simulate import simulate_hinge
from magfree.tracking import online_chunks


@pytest.fixture(scope="module")
def rec():
    return simulate_hinge(duration=8.0, rate=100.0, seed=5)


def test_pieces_joined_in_order_and_one_piece_as_it_is():
    q = np.arange(12.0).reshape(3, 4)
    one = online_chunks.no_output(q[:1], q[:1], np.array([True]))
    two = online_chunks.no_output(q[1:], q[1:], np.array([False, True]))
    assert online_chunks.joined([one]) is one
    both = online_chunks.joined([one, two])
    assert np.array_equal(both.quat1, q) and np.array_equal(both.rest, [True, False, True])
    assert np.isnan(both.joint_angle).all() and both.joint_angle.shape == (3,)
    assert both.mount == one.mount


def test_a_few_samples_as_updates_give_the_numbers_of_update(rec):
    args = (rec.rate, rec.axis1, rec.axis2)
    by_update, few = magfree.HingeTracker(*args), magfree.HingeTracker(*args)
    angles = []
    for k in range(len(rec.t)):
        by_update.update(rec.gyr1[k], rec.acc1[k], rec.gyr2[k], rec.acc2[k])
        angles.append(by_update.joint_angle)
    out = []
    for a in range(0, len(rec.t), 10):  # chunks of 10 samples: below update_batch's threshold
        b = a + 10
        online_chunks.by_samples(few, rec.gyr1[a:b], rec.acc1[a:b], rec.gyr2[a:b], rec.acc2[a:b])
        out.append(few.last_chunk.joint_angle)
    angle = np.concatenate(out)
    assert np.isfinite(angle[-100:]).all()
    assert np.array_equal(angle, np.array(angles), equal_nan=True)


def test_the_last_sample_held_and_an_empty_chunk_holds_nothing(rec):
    tr = magfree.HingeTracker(rec.rate, rec.axis1, rec.axis2)
    tr.update_batch(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)
    chunk = tr.last_chunk
    assert tr.joint_angle == chunk.joint_angle[-1] and np.isfinite(tr.joint_angle)
    tr.joint_angle = 1.5
    online_chunks.hold_last(tr, online_chunks.joined([chunk]))
    assert tr.joint_angle == chunk.joint_angle[-1]
    empty = online_chunks.no_output(np.empty((0, 4)), np.empty((0, 4)), np.empty(0, bool))
    online_chunks.hold_last(tr, empty)
    assert tr.joint_angle == chunk.joint_angle[-1]
