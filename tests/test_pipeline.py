import pytest

from smocknb import ParameterError, Pipeline, load_pattern
from smocknb.stages.registry import STAGE_NAMES, STAGES


def test_six_stages_in_order():
    assert STAGE_NAMES == ("closing", "field", "cut", "open", "optimize", "preview")


def test_params_round_trip():
    p = Pipeline(pattern="braid", closing__eta=0.25)
    params = p.get_params()
    assert params["closing__eta"] == 0.25
    q = Pipeline(pattern="braid").set_params(**params)
    assert q.get_params() == params


@pytest.mark.parametrize("key, msg", [("feild__symmetry", "Did you mean 'field__symmetry'"),
                                      ("closing__etta", "Did you mean 'closing__eta'"),
                                      ("eta", "stage__name")])
def test_unknown_parameter_suggests(key, msg):
    with pytest.raises(ParameterError, match=msg):
        Pipeline(pattern="arrow").set_params(**{key: 1})


@pytest.mark.parametrize("key, value", [("closing__eta", 2.0), ("closing__eta", "a"),
                                        ("closing__steps", 0),
                                        ("closing__steps", 2.5), ("field__symmetry", 5),
                                        ("closing__eta", float("nan"))])
def test_bad_values_rejected(key, value):
    p = Pipeline(pattern="arrow")
    with pytest.raises(ParameterError):
        p.set_params(**{key: value})
    assert p.get_params()[key] == Pipeline(pattern="arrow").get_params()[key]  # unchanged


def test_status_cache_and_invalidation():
    p = Pipeline(pattern="arrow")
    assert set(p.status().values()) == {"missing"}
    p.run(until="closing")
    assert p.status()["closing"] == "ready"
    first = p.closing
    p.run(until="closing")
    assert p.closing is first  # cached
    p.set_params(closing__eta=0.5)
    assert p.status()["closing"] == "stale"
    p.run()
    assert p.closing is not first and p.closing.closed.eta == 0.5
    p.set_params(closing__eta=0.0)
    p.run()
    assert p.status()["closing"] == "ready"


def test_changing_the_pattern_invalidates():
    p = Pipeline(pattern="arrow").run()
    p.set_params(pattern="braid")
    assert p.status()["closing"] == "stale"
    assert p.run().closing.pattern.name == "braid"


def test_fingerprint_depends_on_content_not_name():
    a = load_pattern("arrow")
    b = a.with_lines(a.lines, name="my_arrow")
    assert Pipeline(pattern=a).fingerprint("closing") == Pipeline(pattern=b).fingerprint("closing")


def test_field_needs_a_mesh():
    p = Pipeline(pattern="arrow")
    with pytest.raises(ParameterError, match="needs a target surface"):
        p.run(until="field")
    assert p.status()["closing"] == "ready"


def test_all_stages_compute_and_only_stale_ones_rerun():
    assert all(s.run is not None for s in STAGES)
    p = Pipeline(mesh="builtin:flat", pattern="braid", field__lines=40, preview__subdivisions=0)
    p.run(until="preview")
    assert set(p.status().values()) == {"ready"}
    field = p.field
    p.set_params(optimize__schedule="authors")
    assert p.status() == {"closing": "ready", "field": "ready", "cut": "ready", "open": "ready",
                          "optimize": "stale", "preview": "stale"}
    p.run(until="preview")
    assert p.field is field


def test_unknown_stage():
    with pytest.raises(ParameterError, match="Did you mean 'preview'"):
        Pipeline().run(until="preveiw")


def test_repr_is_deterministic_and_html():
    a, b = Pipeline(pattern="arrow"), Pipeline(pattern="arrow")
    assert repr(a) == repr(b)
    assert "closing" in a._repr_html_() and "<table" in a._repr_html_()
    a.run()
    b.run()
    assert repr(a.closing) == repr(b.closing)
    assert "<svg" in a.closing._repr_html_()


def test_inputs_are_not_mutated():
    pat = load_pattern("arrow")
    before = pat.to_json()
    Pipeline(pattern=pat).run()
    assert pat.to_json() == before


def test_results_are_frozen():
    r = Pipeline(pattern="arrow").run().closing
    with pytest.raises(AttributeError):
        r.flexes = 3
    with pytest.raises(ValueError):
        r.tangram.positions[0, 0] = 9.0


def test_pipeline_survives_pickle_and_deepcopy():
    """A notebook's pipeline can be saved and reloaded (pickle) or branched (deepcopy) with its results."""
    import copy
    import pickle

    p = Pipeline(mesh="builtin:flat", pattern="braid", field__lines=40, closing__eta=0.25)
    p.run(until="cut")
    for q in (pickle.loads(pickle.dumps(p)), copy.deepcopy(p)):
        assert q.get_params() == p.get_params()
        assert q.status() == p.status()
        assert q.cut.n_lines == p.cut.n_lines
        q.set_params(closing__eta=0.5)  # the copy's parameters are its own
        assert q.status()["closing"] == "stale" and p.status()["closing"] == "ready"


def test_one_run_fingerprints_each_stage_once(monkeypatch):
    """A run computes every stage's fingerprint once (each stage's used to recompute all its upstream ones)
    and caches each result under the fingerprint ``fingerprint()`` gives."""
    import smocknb.pipeline as pipeline_module

    p = Pipeline(mesh="builtin:flat", pattern="braid", field__lines=40, preview__subdivisions=0)
    calls = []
    own = pipeline_module._fp
    monkeypatch.setattr(pipeline_module, "_fp", lambda obj: calls.append(obj[0]) or own(obj))
    p.run(until="preview")
    assert sorted(calls) == sorted(STAGE_NAMES)
    monkeypatch.setattr(pipeline_module, "_fp", own)
    assert all(p._cache[s][0] == p.fingerprint(s) for s in STAGE_NAMES)
    assert set(p.status().values()) == {"ready"}


def test_parameters_changed_during_a_run_leave_no_result_filed_as_current_for_other_inputs():
    """A progress callback that changes parameters mid-run: a later stage's parameter is used by that stage
    (cached as current); an earlier stage's makes it and every result built on its old value stale."""
    p = Pipeline(mesh="builtin:flat", pattern="braid", field__lines=40, preview__subdivisions=0)

    def progress(stage, step, value):
        if stage == "optimize" and p.params("preview").iterations != 3:
            p.set_params(preview__iterations=3)

    p.run(until="preview", progress=progress)
    assert p._cache["preview"][0] == p.fingerprint("preview")
    assert set(p.status().values()) == {"ready"}

    q = Pipeline(mesh="builtin:flat", pattern="braid", field__lines=40, preview__subdivisions=0)

    def upstream(stage, step, value):
        if stage == "optimize" and q.params("field").rotation != 10.0:
            q.set_params(field__rotation=10.0)

    q.run(until="preview", progress=upstream)
    assert q.status() == {"closing": "ready", "field": "stale", "cut": "stale", "open": "stale",
                          "optimize": "stale", "preview": "stale"}
