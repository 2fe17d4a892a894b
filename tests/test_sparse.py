"""The shared sparse ``partial_fit`` loop (RDS, LMDS, GP-DS): keep iff missed by more than c_bar, atomic."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rds_gym.generators import reshaping
from rds_gym.gp import GaussianProcess
from rds_gym.gp.sparse import Offer, sparse_update, truncate

HP = {"signal_variance": 1.0, "squared_length_scale": 0.5, "noise_variance": 0.01}

finite = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)
points = st.lists(st.tuples(finite, finite, finite, finite), min_size=1, max_size=25)


class Boom(RuntimeError):
    pass


def test_the_loop_is_the_one_reshaping_uses():
    assert reshaping.sparse_update is sparse_update
    assert reshaping.truncate is truncate


@settings(max_examples=60, deadline=None)
@given(rows=points, c_bar=st.floats(0.0, 2.0))
def test_a_point_is_kept_iff_the_prediction_misses_it_by_more_than_c_bar(rows, c_bar):
    # A prediction that does not depend on what was kept: the rule alone decides.
    offers = [Offer(np.array([a]), np.array([b, c]), np.array([d, 0.0])) for a, b, c, d in rows]
    kept: list[int] = []
    n = sparse_update(
        offers,
        c_bar=c_bar,
        predict=lambda o: o.target,
        prior=lambda o: o.target,
        add=lambda o: kept.append(next(i for i, p in enumerate(offers) if p is o)),
        rollback=lambda: pytest.fail("nothing failed"),
        empty=True,
    )
    expected = [i for i, o in enumerate(offers) if np.linalg.norm(o.y - o.target) > c_bar]
    assert kept == expected and n == len(expected)


def _offers(rows):
    return [Offer(np.array([a, b]), np.array([c, d])) for a, b, c, d in rows]


@settings(max_examples=40, deadline=None)
@given(rows=points, c_bar=st.floats(0.0, 1.5), first=st.sampled_from(["threshold", "always"]))
def test_with_a_gp_each_decision_is_the_rule_on_the_points_kept_before_it(rows, c_bar, first):
    offers = _offers(rows)
    gp = GaussianProcess(**HP)
    kept_idx: list[int] = []

    def add(o):
        gp.add(o.x, o.y)
        kept_idx.append(next(i for i, p in enumerate(offers) if p is o))

    sparse_update(
        offers,
        c_bar=c_bar,
        predict=lambda o: gp.predict(o.x),
        add=add,
        rollback=lambda: pytest.fail("nothing failed"),
        empty=True,
        first_point=first,
    )
    # Replay independently: a fresh GP on the points kept before offer i predicts offer i.
    for i, o in enumerate(offers):
        before = [j for j in kept_idx if j < i]
        if not before:
            if first == "always":
                assert i in kept_idx  # the first offer to an empty model
                continue
            y_hat = np.zeros(2)
        else:
            ref = GaussianProcess(**HP).fit(
                np.array([offers[j].x for j in before]), np.array([offers[j].y for j in before])
            )
            y_hat = ref.predict(o.x)
        miss = float(np.linalg.norm(o.y - y_hat))
        if abs(miss - c_bar) < 1e-6:
            continue  # at the threshold the last bits decide
        assert (i in kept_idx) == (miss > c_bar), (i, miss, c_bar)


@settings(max_examples=40, deadline=None)
@given(
    start=points,
    more=points,
    fail_at=st.integers(0, 30),
    where=st.sampled_from(["add", "predict", "offers"]),
)
def test_a_failure_rolls_every_point_of_the_call_back(start, more, fail_at, where):
    gp = GaussianProcess(**HP).fit(np.array([r[:2] for r in start]), np.array([r[2:] for r in start]))
    X0, Y0 = np.array(gp.X_train_), np.array(gp.Y_train_)
    n0 = gp.n_train_
    calls = {"add": 0, "predict": 0, "offers": 0}

    def tick(what):
        if what == where and calls[what] == fail_at:
            raise Boom(what)
        calls[what] += 1

    def offers():
        for o in _offers(more):
            tick("offers")
            yield o

    def predict(o):
        tick("predict")
        return gp.predict(o.x)

    def add(o):
        tick("add")
        gp.add(o.x, o.y)

    rolled_back = []
    try:
        sparse_update(
            offers(),
            c_bar=0.0,
            predict=predict,
            add=add,
            rollback=lambda: rolled_back.append(truncate(gp, n0)),
            empty=False,
        )
    except Boom:
        assert rolled_back and gp.n_train_ == n0
        np.testing.assert_array_equal(gp.X_train_, X0)
        np.testing.assert_array_equal(gp.Y_train_, Y0)
    else:
        assert not rolled_back and calls[where] <= fail_at  # never reached the failing call


def test_without_a_prediction_every_point_is_kept_and_a_bad_rule_is_named():
    offers = _offers([(0, 0, 0, 0), (0, 0, 0, 0)])
    seen = []
    n = sparse_update(offers, c_bar=5.0, predict=None, add=seen.append, rollback=lambda: None, empty=False)
    assert n == 2 and seen == offers
    with pytest.raises(ValueError, match="first_point"):
        sparse_update(
            offers, c_bar=0, predict=None, add=seen.append, rollback=lambda: None, empty=True, first_point="x"
        )


def test_truncate_leaves_a_gp_without_additions_alone():
    truncate(None, 0)
    gp = GaussianProcess(**HP).fit(np.zeros((2, 1)) + [[0.0], [1.0]], np.zeros(2))
    truncate(gp, 2)
    assert gp.n_train_ == 2
