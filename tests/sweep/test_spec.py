"""``load_sweep_spec`` and ``iter_tasks``: what a spec may say, and the tasks it makes."""

from __future__ import annotations

import pytest
from sweep_helpers import write_spec

from kinteach.errors import InputError
from kinteach.sweep.spec import load_sweep_spec
from kinteach.sweep.tasks import iter_tasks


def test_grid_is_the_product_in_order(tmp_path) -> None:
    """A 2 x 3 grid makes 6 tasks, first key slowest, each with its values and a distinct id."""
    spec = load_sweep_spec(
        write_spec(tmp_path, '"teach.force.0.magnitude" = [5.0, 10.0]\nf-s = [10.0, 15.0, 20.0]')
    )
    tasks = list(iter_tasks(spec))
    assert spec.n_tasks == 6 and len(tasks) == 6
    assert [t.params for t in tasks][:4] == [
        (("teach.force.0.magnitude", 5.0), ("f-s", 10.0)),
        (("teach.force.0.magnitude", 5.0), ("f-s", 15.0)),
        (("teach.force.0.magnitude", 5.0), ("f-s", 20.0)),
        (("teach.force.0.magnitude", 10.0), ("f-s", 10.0)),
    ]
    assert len({t.id for t in tasks}) == 6
    assert tasks[3].options["f-s"] == 10.0 and tasks[3].teach == {"teach.force.0.magnitude": 10.0}


def test_ids_depend_on_inputs_not_on_paths(tmp_path) -> None:
    """The same spec in two folders names its tasks the same; changing a file's content (the
    teach script) renames them."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    ids = [
        [t.id for t in iter_tasks(load_sweep_spec(write_spec(tmp_path / d, "f-s = [10.0, 15.0]")))]
        for d in ("a", "b")
    ]
    assert ids[0] == ids[1]
    (tmp_path / "b" / "push.toml").write_text((tmp_path / "b" / "push.toml").read_text() + "\n#")
    from kinteach.sweep.tasks import file_sha256

    file_sha256.cache_clear()
    changed = [t.id for t in iter_tasks(load_sweep_spec(tmp_path / "b" / "spec.toml"))]
    assert set(changed).isdisjoint(ids[0])


def test_random_draws_are_seeded_and_in_range(tmp_path) -> None:
    """[random] adds n draws per grid point, inside their bounds, the same for the same seed and
    different for another seed."""
    extra = ""
    rnd = '[random]\nn = 4\nseed = {}\n"teach.force.0.start" = {{ uniform = [0.02, 0.1] }}\n'

    def starts(seed: int) -> list[float]:
        p = write_spec(tmp_path, "f-s = [10.0, 15.0]\n" + rnd.format(seed), extra)
        spec = load_sweep_spec(p)
        tasks = list(iter_tasks(spec))
        assert len(tasks) == spec.n_tasks == 8
        return [dict(t.params)["teach.force.0.start"] for t in tasks]

    a, b, c = starts(0), starts(0), starts(1)
    assert a == b and a != c
    assert all(0.02 <= v <= 0.1 for v in a + c)
    assert a[:4] == a[4:]  # draw r is the same at every grid point


@pytest.mark.parametrize(
    ("grid", "extra", "base", "key"),
    [
        ('"f-q" = [1.0]', "", "", "f-q"),
        ("f-s = 10.0", "", "", "grid.f-s"),
        ('f-s = ["high"]', "", "", "grid.f-s"),
        ("f-s = [-3.0]", "", "", "grid.f-s"),
        ('"teach.force.0.magnitudes" = [1.0]', "", "", "teach.force.0.magnitudes"),
        ('"teach.force.3.magnitude" = [1.0]', "", "", "teach.force.3.magnitude"),
        ('"teach.force.0.magnitude" = [-5.0]', "", "", "grid.teach.force.0.magnitude"),
        ("f-s = [10.0]", "refine = { eta = [1.5] }", "", "refine.eta"),
        ("f-s = [10.0]", "colour = 3", "", "colour"),
        ("f-s = [10.0]", "", "log-rate = -1.0", "log-rate"),
        ("f-s = [10.0]", "", 'controller-config = "none.toml"', "base.controller-config"),
    ],
)
def test_bad_specs_name_the_key(tmp_path, grid, extra, base, key) -> None:
    """Each mistake is an InputError that names the spec file and the offending key."""
    with pytest.raises(InputError) as e:
        load_sweep_spec(write_spec(tmp_path, grid, extra, base))
    assert key in str(e.value) and "spec.toml" in str(e.value)
