"""The learners share one interface, gvf.learners.Learner: each of the three implements every member, with the
protocol's arguments first, and make_learner / load_learner give back a Learner of the right class."""
import inspect

import numpy as np
import pytest

from gvf.learners import AutostepHorde, GTDHorde, Horde, Learner, load_learner, make_learner

MEMBERS = [m for m in ("predict", "update", "reset_traces", "weights", "hyperparameters", "save")]


@pytest.mark.parametrize("cls", [Horde, GTDHorde, AutostepHorde])
def test_each_learner_defines_the_protocol(cls):
    for m in MEMBERS:
        assert m in vars(cls), f"{cls.__name__} does not define {m}"
    for m in ("predict", "update"):
        want = list(inspect.signature(getattr(Learner, m)).parameters)
        got = list(inspect.signature(getattr(cls, m)).parameters)
        assert got[:len(want)] == want, (cls.__name__, m, got)
        extra = list(inspect.signature(getattr(cls, m)).parameters.values())[len(want):]
        assert all(p.default is not inspect.Parameter.empty for p in extra), (cls.__name__, m, extra)


@pytest.mark.parametrize("kw,cls", [({}, Horde), ({"algorithm": "gtd"}, GTDHorde),
                                    ({"step_size": "autostep"}, AutostepHorde)])
def test_make_and_load_give_a_learner(tmp_path, kw, cls):
    learner = make_learner(16, np.array([0.5, 0.9]), lam=0.5, alpha=0.1, trace="accumulating", form="cumulative", **kw)
    assert type(learner) is cls and isinstance(learner, Learner)
    learner.update(np.array([1, 3]), np.array([2, 3]), np.array([1.0, 0.0]))
    learner.save(tmp_path / "l")
    again = load_learner(tmp_path / "l")
    assert type(again) is cls and isinstance(again, Learner)
    np.testing.assert_array_equal(again.weights, learner.weights)


def test_an_object_without_update_is_not_a_learner():
    class NoUpdate:
        n_features, n_gvf, names, gamma, t = 1, 1, ["a"], np.zeros(1), 0

        def predict(self, active):
            return np.zeros(1)

    assert not isinstance(NoUpdate(), Learner)
