"""The final validity check of an optimize run is computed once per final layout."""

import warnings

import numpy as np

import smocknb
from smocknb.mesh import builtin_mesh
from smocknb.stages import optimize as opt


def test_final_validity_is_checked_once_and_only_for_a_read_only_layout(monkeypatch):
    calls = []
    real = opt.fabric_validity

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(opt, "fabric_validity", counting)
    p = smocknb.Pipeline(mesh=builtin_mesh("hemisphere", resolution=16), pattern="arrow", field__lines=60)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="optimize")
    # the fallback's verdict on the direct run and the stage's result read the same layout: one check
    assert len(calls) == 1
    inputs = {"cut": p.cut, "open": p.open}
    Y = p.optimize.Y_open
    assert not Y.flags.writeable
    assert opt._final_validity(inputs, Y) == p.optimize.validity and len(calls) == 1
    W = np.array(Y)  # a writable layout may change after its check: checked again every time
    assert opt._final_validity(inputs, W) == p.optimize.validity
    assert opt._final_validity(inputs, W) == p.optimize.validity and len(calls) == 3
    Z = np.array(Y)
    Z[0] += 1e-3  # another layout of the same run
    Z.flags.writeable = False
    opt._final_validity(inputs, Z)
    assert len(calls) == 4
