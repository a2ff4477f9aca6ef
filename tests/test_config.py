"""Scene files: typed settings, one-line errors naming the key, overrides by dotted path."""

import pytest

from vesicle.errors import ConfigError
from vesicle.scene.loader import Scene, apply_overrides, load_scene
from vesicle.scene.settings import describe


def _load(**data):
    return load_scene(None, data=data)


def test_defaults_load_and_validate():
    scene = load_scene(None)
    assert isinstance(scene, Scene) and scene.h == pytest.approx(0.02)


@pytest.mark.parametrize("data,key", [
    ({"grid": {"mm": 3}}, "grid.mm"),
    ({"model": {"eps": "small"}}, "model.eps"),
    ({"model": {"eps": 0.0}}, "model.eps"),
    ({"model": {"eps": -1.0}}, "model.eps"),
    ({"grid": {"m": 2.5}}, "grid.m"),
    ({"grid": {"variant": "edge"}}, "grid.variant"),
    ({"grid": {"m": 101, "n": 101, "quadrature": "simpson"}, "domain": {"r_max": 2.02, "z_length": 2.02}}, "grid.n"),
    ({"grid": {"m": 10, "n": 10}}, "model.eps"),  # h = 0.2 > 2 eps
    ({"grid": {"m": 100, "n": 50}}, "grid.n"),    # not square
    ({"solver": {"newton_min": 6}}, "solver.newton_min"),
    ({"solver": {"linear_solver": "magic"}}, "solver.linear_solver"),
    ({"seed": {"centre": 9.0}}, "seed.centre"),
    ({"nonsense": 1}, "nonsense"),
    ({"model": {"pin_centre": "yes"}}, "model.pin_centre"),
    # checks of a scene about to run (issue 12; tests/test_hostile.py runs them as a user would)
    ({"name": "a/b"}, "name"),
    ({"name": ""}, "name"),
    ({"name": "é" * 101}, "name"),
    ({"seed": {"shape": "blob"}}, "seed.shape"),
    ({"seed": {"shape": "file"}}, "seed.file"),
    ({"model": {"alpha": 1e-5}}, "model.alpha"),
    ({"model": {"alpha": 9.0}, "domain": {"r_max": 1.0, "z_length": 2.0}, "grid": {"m": 50, "n": 100}},
     "model.alpha"),
    ({"model": {"beta": 200.0}}, "model.beta"),
    ({"continuation": {"legs": [{"to": 7.0}, {"to": 500.0}]}}, "continuation.legs[1].to"),
    ({"continuation": {"step": 1e-4}}, "continuation.step"),
    ({"continuation": {"legs": [{"to": 7.0, "step": 1e-4}]}}, "continuation.legs[0].step"),
    ({"continuation": {"step_min": 1e-12, "step": 1e-3}}, "continuation.step_min"),
    ({"continuation": {"jump_tolerance": 1e-12}}, "continuation.jump_tolerance"),
    ({"continuation": {"eigenvalues": 51}}, "continuation.eigenvalues"),
    ({"continuation": {"perturbation": 2.0}}, "continuation.perturbation"),
    ({"model": {"kappa": 1e-9}}, "model.m_volume"),
    ({"model": {"m_volume": 1.0, "m_area": 1e14}}, "model.m_area"),
    ({"solver": {"tolerance": 0.5}}, "solver.tolerance"),
    ({"solver": {"dt_min": 1e-40, "dt_initial": 1e-30}}, "solver.dt_min"),
    ({"solver": {"max_steps": 2**63}}, "solver.max_steps"),
    ({"grid": {"m": 10**400}}, "grid.m"),
    ({"model": {"eps": 10**400}}, "model.eps"),
])
def test_bad_values_name_their_key(data, key):
    with pytest.raises(ConfigError) as info:
        _load(**data)
    message = str(info.value)
    assert message.startswith(key), message
    assert "\n" not in message


def test_yaml_scientific_notation_is_a_number(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_text("model: {m_volume: 1.0e5, m_area: 2e5}\n")
    scene = load_scene(path)
    assert scene.model.m_volume == 1e5 and scene.model.m_area == 2e5


def test_yaml_syntax_error_names_the_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("model:\n  eps: 0.03\n  beta: [1, 2\n")
    with pytest.raises(ConfigError, match=r"line \d+"):
        load_scene(path)


def test_missing_file():
    with pytest.raises(ConfigError, match="no such config file"):
        load_scene("does/not/exist.yaml")


def test_a_directory_is_not_a_config_file(tmp_path):
    with pytest.raises(ConfigError, match="is a directory, not a regular file"):
        load_scene(tmp_path)


def test_the_kappa_scaled_penalties_are_accepted():
    """What the refusal of model.kappa = 1e-9 with M = 1e5 suggests must load."""
    scene = load_scene(None, ["model.kappa=1e-9", "model.m_volume=1e-4", "model.m_area=1e-4"])
    assert scene.model.m_volume == 1e-4


def test_overrides_by_dotted_path():
    data = apply_overrides({"model": {"eps": 0.03}}, ["model.eps=0.02", "grid.m=50", "seed.shape=torus"])
    assert data == {"model": {"eps": 0.02}, "grid": {"m": 50}, "seed": {"shape": "torus"}}
    scene = load_scene(None, ["model.beta=6.5", "solver.plain_newton=false"])
    assert scene.model.beta == 6.5 and scene.solver.plain_newton is False


def test_bad_override_is_a_config_error():
    with pytest.raises(ConfigError, match="key=value"):
        load_scene(None, ["model.eps"])
    with pytest.raises(ConfigError, match="model.eps"):
        load_scene(None, ["model.eps.sub=1"])


def test_every_setting_is_documented():
    for key, _type, _default, doc in describe(Scene):
        assert doc.strip(), f"{key} has no documentation"


def test_shipped_configs_load():
    """Every file in configs/ is a valid scene, sweep (vesicle sweep) or study (vesicle trade)."""
    import pathlib

    configs = sorted(pathlib.Path(__file__).parent.parent.joinpath("configs").glob("*.yaml"))
    assert configs
    for path in configs:
        errors = []
        for loader in _loaders():
            try:
                loader(path)
                break
            except ConfigError as exc:
                errors.append(str(exc))
        else:
            raise AssertionError(f"{path.name} loads as nothing: {errors}")


def _loaders():
    yield load_scene
    from vesicle.sweep import plan_sweep

    yield plan_sweep
    try:
        from vesicle.studies.trade import load_trade
    except ImportError:
        return
    yield load_trade


# ---------------------------------------------- issue 21: the scene's format version
@pytest.mark.parametrize("extra, method, constraints", [
    ([], "natural", "penalty"),  # no key: version 1, every scene written before arclength
    (["version=2"], "arclength", "exact"),
    (["version=2", "continuation.method=natural"], "natural", "exact"),
    (["version=2", "continuation.method=natural", "model.constraints=penalty"], "natural",
     "penalty"),
    (["version=1", "continuation.method=arclength", "model.constraints=exact"],
     "arclength", "exact"),
])
def test_the_scene_version_sets_the_methods_defaults(extra, method, constraints):
    scene = load_scene("configs/tutorial.yaml", extra)
    assert (scene.continuation.method, scene.model.constraints) == (method, constraints)


def test_a_stored_version_2_scene_reads_as_it_was_run():
    from vesicle.scene.loader import scene_from_json

    scene = load_scene("configs/tutorial.yaml", ["version=2"])
    again = scene_from_json(scene.to_json())
    assert again == scene and again.continuation.method == "arclength"


@pytest.mark.parametrize("extra, key", [(["version=3"], "version"),
                                        (["version=2", "model.m_area=0"],
                                         "continuation.parameter")])
def test_a_bad_version_or_what_version_2_cannot_run_names_the_key(extra, key):
    with pytest.raises(ConfigError) as error:
        load_scene("configs/tutorial.yaml", extra)
    assert str(error.value).startswith(f"{key}:") and "\n" not in str(error.value)
