"""The animal library: built-in animals, user folders (--library, ZOOMORPH_LIBRARY),
shadowing, errors, and atomic saving."""
from __future__ import annotations

import os
import tomllib
from dataclasses import replace

import pytest

import zoomorph as zm
import zoomorph._atomic as atomic
from zoomorph.errors import ValidationError, ZoomorphError
from zoomorph.skeleton import BUILTIN_DIR, FOOT_POSTURES, load_animal_file, problems_skeleton, save_animal
from zoomorph.skeleton.library import ENV_VAR, library_dirs

NAMES = zm.animal_names()
REQUIRED = ("dog", "small_dog", "wolf", "cheetah", "lion", "cat", "stag", "donkey", "horse", "camel", "bison",
            "hippo", "rhino", "asian_elephant", "african_elephant", "pig", "cow", "giraffe", "brown_bear", "rat")

@pytest.fixture(autouse=True)
def _no_env_library(monkeypatch):
    monkeypatch.delenv(ENV_VAR, raising=False)


def write_animal(folder, name: str, base: str = "horse", **changes):
    sk = replace(zm.animal(base), name=name, **changes)
    return save_animal(sk, folder / f"{name}.toml")


# ------------------------------------------------------------------ built-in animals
def test_library_has_the_required_animals():
    assert len(NAMES) >= 21
    missing = set(REQUIRED) - set(NAMES)
    assert not missing, missing
    assert NAMES == sorted(NAMES)
    assert sorted(p.stem for p in BUILTIN_DIR.glob("*.toml")) == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_library_animal_validates_and_cites(name):
    path = BUILTIN_DIR / f"{name}.toml"
    sk = load_animal_file(path)  # raises on any problem
    assert problems_skeleton(sk) == []
    assert sk.name == name == path.stem
    assert sk.foot_posture in FOOT_POSTURES
    assert sk.mass_kg > 0
    assert sk.common_name and sk.species and sk.description
    assert len(sk.sources) >= 1
    for s in sk.sources:
        assert s.cite.strip(), s
        assert s.used_for.strip(), f"{name}: source {s.cite[:40]!r} does not say what it was used for"
    assert sk.notes and all(v.strip() for v in sk.notes.values())
    # the raw file has no keys the loader would silently drop
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    assert isinstance(raw["sources"], list) and raw["sources"]


@pytest.mark.parametrize("name", NAMES)
def test_inferred_posture_matches_foot_posture(name):
    sk = zm.animal(name)
    assert sk.inferred_posture == sk.foot_posture


def test_brown_bear_is_plantigrade_and_horse_unguligrade():
    assert zm.animal("brown_bear").foot_posture == zm.animal("brown_bear").inferred_posture == "plantigrade"
    assert zm.animal("horse").inferred_posture == "unguligrade"
    assert zm.animal("dog").inferred_posture == "digitigrade"


def test_horse_hip_height_is_the_reference():
    assert zm.animal("horse").hip_height == pytest.approx(1.298572, abs=1e-3)


def test_animal_is_cached_and_immutable():
    a, b = zm.animal("horse"), zm.animal("horse")
    assert a is b
    with pytest.raises(Exception):
        a.name = "x"  # frozen


def test_animals_returns_all_sorted():
    sks = zm.animals()
    assert [s.name for s in sks] == NAMES


# ------------------------------------------------------------------ user folders
def test_library_argument_adds_user_animals(tmp_path):
    write_animal(tmp_path, "zebra", mass_kg=350.0)
    assert "zebra" not in zm.animal_names()
    names = zm.animal_names(tmp_path)
    assert "zebra" in names and set(NAMES) <= set(names)
    assert zm.animal("zebra", tmp_path).mass_kg == 350.0
    assert zm.animal("zebra", [str(tmp_path)]).mass_kg == 350.0
    assert "zebra" in [s.name for s in zm.animals(tmp_path)]
    with pytest.raises(ZoomorphError, match="unknown animal 'zebra'"):
        zm.animal("zebra")


def test_env_var_adds_user_animals(tmp_path, monkeypatch):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    write_animal(a, "quagga")
    write_animal(b, "okapi", base="giraffe")
    monkeypatch.setenv(ENV_VAR, f"{a}{os.pathsep}{b}")
    names = zm.animal_names()
    assert {"quagga", "okapi"} <= set(names)
    assert zm.animal("okapi").foot_posture == "unguligrade"
    assert library_dirs()[-1] == BUILTIN_DIR


def test_user_animal_shadows_builtin(tmp_path, monkeypatch):
    write_animal(tmp_path, "horse", mass_kg=111.0)
    assert zm.animal("horse", tmp_path).mass_kg == 111.0
    assert zm.animal_names(tmp_path).count("horse") == 1
    assert zm.animal("horse").mass_kg == 500.0  # the built-in one is untouched
    monkeypatch.setenv(ENV_VAR, str(tmp_path))
    assert zm.animal("horse").mass_kg == 111.0


def test_library_argument_shadows_env_var(tmp_path, monkeypatch):
    env, arg = tmp_path / "env", tmp_path / "arg"
    env.mkdir()
    arg.mkdir()
    write_animal(env, "horse", mass_kg=222.0)
    write_animal(arg, "horse", mass_kg=333.0)
    monkeypatch.setenv(ENV_VAR, str(env))
    assert zm.animal("horse").mass_kg == 222.0
    assert zm.animal("horse", arg).mass_kg == 333.0


def test_edited_user_file_is_reloaded(tmp_path):
    p = write_animal(tmp_path, "pony", mass_kg=200.0)
    assert zm.animal("pony", tmp_path).mass_kg == 200.0
    write_animal(tmp_path, "pony", mass_kg=210.0)
    st = p.stat()
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns + 10_000_000))  # a new mtime even on coarse clocks
    assert zm.animal("pony", tmp_path).mass_kg == 210.0


def test_bad_user_animal_is_reported(tmp_path):
    (tmp_path / "broken.toml").write_text('name = "broken"\nfoot_posture = "hooved"\n', encoding="utf-8")
    with pytest.raises(ValidationError) as ei:
        zm.animal("broken", tmp_path)
    assert "broken.toml" in str(ei.value) and "foot_posture" in str(ei.value)


def test_missing_library_folder(tmp_path, monkeypatch):
    with pytest.raises(ZoomorphError, match="does not exist"):
        zm.animal_names(tmp_path / "nope")
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "nope2"))
    with pytest.raises(ZoomorphError, match="nope2 does not exist"):
        zm.animal("horse")


def test_unknown_name_lists_known_names(tmp_path):
    write_animal(tmp_path, "zebra")
    with pytest.raises(ZoomorphError) as ei:
        zm.animal("unicorn", tmp_path)
    msg = str(ei.value)
    assert "unknown animal 'unicorn'" in msg
    for n in NAMES + ["zebra"]:
        assert n in msg


def test_animal_by_path(tmp_path):
    p = write_animal(tmp_path, "zebra", mass_kg=300.0)
    assert zm.animal(str(p)).mass_kg == 300.0


# ------------------------------------------------------------------ atomic save
def _listing(folder):
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize("where", ["write", "fsync", "replace"])
def test_save_animal_is_atomic(tmp_path, monkeypatch, where):
    target = tmp_path / "horse.toml"
    save_animal(zm.animal("horse"), target)
    before = target.read_bytes()

    def boom(*a, **k):
        raise OSError(28, "No space left on device")

    if where == "write":
        real_fdopen = os.fdopen

        class HalfWriter:
            def __init__(self, f):
                self.f = f

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                self.f.close()
                return False

            def write(self, data):
                self.f.write(data[: len(data) // 2])  # half of the new file reaches the disk
                self.f.flush()
                boom()

        monkeypatch.setattr(atomic.os, "fdopen", lambda fd, mode: HalfWriter(real_fdopen(fd, mode)))
    elif where == "fsync":
        monkeypatch.setattr(atomic.os, "fsync", boom)
    else:
        monkeypatch.setattr(atomic.os, "replace", boom)

    with pytest.raises(ZoomorphError, match="cannot write .*horse.toml.*No space left"):
        save_animal(zm.animal("donkey").renamed("horse"), target)
    monkeypatch.undo()
    assert target.read_bytes() == before
    assert _listing(tmp_path) == ["horse.toml"]  # no temporary file left behind
    assert load_animal_file(target).mass_kg == 500.0


def test_save_animal_interrupted(tmp_path, monkeypatch):
    """A KeyboardInterrupt mid-write also leaves the old file and no temporary file."""
    target = tmp_path / "dog.toml"
    save_animal(zm.animal("dog"), target)
    before = target.read_bytes()

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(atomic.os, "fsync", interrupt)
    with pytest.raises(KeyboardInterrupt):
        save_animal(zm.animal("cat").renamed("dog"), target)
    monkeypatch.undo()
    assert target.read_bytes() == before
    assert _listing(tmp_path) == ["dog.toml"]


def test_save_animal_into_missing_folder(tmp_path):
    with pytest.raises(ZoomorphError, match="does not exist"):
        save_animal(zm.animal("dog"), tmp_path / "nope" / "dog.toml")


def test_save_animal_replaces_and_returns_path(tmp_path):
    target = tmp_path / "x.toml"
    assert save_animal(zm.animal("dog").renamed("x"), target) == target
    assert save_animal(zm.animal("cat").renamed("x"), target) == target
    assert load_animal_file(target).mass_kg == zm.animal("cat").mass_kg
    assert _listing(tmp_path) == ["x.toml"]


@pytest.mark.parametrize("name", ["My-Beast", "zebra 2", ""])
def test_save_animal_refuses_a_name_the_file_would_reject(tmp_path, name):
    with pytest.raises(ValidationError, match="name: must be a string of lowercase"):
        save_animal(zm.animal("horse").renamed(name), tmp_path / "x.toml")
    assert _listing(tmp_path) == []


def test_a_missing_animal_file_or_a_near_name_gets_a_helpful_error(tmp_path):
    """A path that is not there is reported as a missing file (not as an unknown library
    name), a folder or a non-TOML file as not an animal file, and a misspelt name gets the
    close library names."""
    with pytest.raises(ZoomorphError, match=r"no animal file '.*nope\.toml' \(no such file\)"):
        zm.animal(str(tmp_path / "nope.toml"))
    (tmp_path / "horse.txt").write_text("x")
    with pytest.raises(ZoomorphError, match=r"an animal file is a \.toml file"):
        zm.animal(str(tmp_path / "horse.txt"))
    with pytest.raises(ZoomorphError, match=r"unknown animal 'hors'; did you mean horse\?"):
        zm.animal("hors")
