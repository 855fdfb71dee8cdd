"""The keyword options are the CLI's flags, with the CLI's defaults and ranges, and the same
inputs, options and seed give the CLI's map."""
import json
import re
import subprocess

import numpy as np
import pytest

import spectral_corr
from spectral_corr import _core

from conftest import DATA

# flags of the CLI that are not options of the method (files, output, verbosity)
NOT_OPTIONS = {"help", "output", "base-map", "viz", "hypothesis-maps", "quiet", "verbose", "version"}
FLAG_LINE = re.compile(
    r"^\s+(?:-\w,)?--(?P<name>[\w-]+)(?: (?P<type>INT|UINT|FLOAT|[\w|-]+))?"
    r"(?::(?:INT|FLOAT) in \[(?P<lo>[^ ]+) - (?P<hi>[^\]]+)\])?(?:=(?P<default>\S+))?"
)


@pytest.fixture(scope="module")
def cli_flags(cli):
    """{flag name with '_': (type, lo, hi, default)} parsed from `spectral_corr --help`."""
    text = subprocess.run([cli, "--help"], capture_output=True, text=True, check=True).stdout
    flags = {}
    for line in text.splitlines():
        m = FLAG_LINE.match(line)
        if m and m["name"] not in NOT_OPTIONS:
            flags[m["name"].replace("-", "_")] = (m["type"], m["lo"], m["hi"], m["default"])
    return flags


def test_option_names_are_the_cli_flags(cli_flags):
    assert set(_core.option_names()) == set(cli_flags)
    assert set(spectral_corr.default_options()) == set(cli_flags)


def test_defaults_are_the_cli_defaults(cli_flags):
    defaults = spectral_corr.default_options()
    for name, (kind, _, _, default) in cli_flags.items():
        if kind is None:  # a flag: off by default
            assert defaults[name] is False, name
        elif name == "geodesics":
            assert defaults[name] == "fast-heat"
        elif default is None:  # --radius: no default shown, 0 = use --samples
            assert defaults[name] == 0, name
        else:
            assert defaults[name] == pytest.approx(float(default)), name


def test_ranges_are_the_cli_ranges(cli_flags):
    for name, (kind, lo, hi, _) in cli_flags.items():
        if lo is None:
            continue
        lo, hi = (int(lo), int(hi)) if kind == "INT" else (float(lo), float(hi))
        _core.describe_options({name: lo})
        _core.describe_options({name: hi})
        step = 1 if kind == "INT" else 1e-6 * max(1.0, abs(hi))
        with pytest.raises(ValueError, match=rf"option {name}=.* is outside \["):
            _core.describe_options({name: hi + step})
        if lo - step != spectral_corr.default_options()[name]:
            with pytest.raises(ValueError, match=rf"option {name}="):
                _core.describe_options({name: lo - step})


def test_unknown_option_is_a_type_error_naming_it(small_pair):
    (V, F), (W, G) = small_pair
    with pytest.raises(TypeError, match="unexpected keyword argument 'sample'"):
        spectral_corr.match(V, F, W, G, sample=100)


@pytest.mark.parametrize(
    "options, error",
    [
        ({"samples": 100.0}, "option samples must be an int, got float"),
        ({"samples": "100"}, "option samples must be an int, got str"),
        ({"samples": True}, "option samples must be an int, got bool"),
        ({"c": "big"}, "option c must be a number, got str"),
        ({"paper": 1}, "option paper must be True or False, got int"),
        ({"geodesics": 3}, "option geodesics must be a str, got int"),
        ({"seed": -1}, None),
    ],
)
def test_option_types(options, error):
    if error is None:
        with pytest.raises(ValueError, match="option seed=-1 is outside"):
            _core.describe_options(options)
    else:
        with pytest.raises(TypeError, match=error):
            _core.describe_options(options)


def test_option_values():
    with pytest.raises(ValueError, match="unknown name 'fast'"):
        _core.describe_options({"geodesics": "fast"})
    with pytest.raises(ValueError, match=r"option c=nan is outside \[0.01, 100\]"):
        _core.describe_options({"c": float("nan")})
    with pytest.raises(ValueError, match=r"option samples=10{30} is outside \[4, 100000\]"):
        _core.describe_options({"samples": 10**30})
    assert "samples=100" in _core.describe_options({"samples": np.int64(100)})
    assert "radius=0.05" in _core.describe_options({"radius": np.float32(0.05).item()})
    paper = _core.describe_options({"paper": True})
    assert "hypotheses=1" in paper and "refine=0" in paper and "area_scale" in paper
    assert "refine_unweighted" in _core.describe_options({"refine_unweighted": True})


def read_map(path):
    return np.array([int(x) for x in path.read_text().split("\n") if x and not x.startswith("#")], dtype=np.int32)


@pytest.mark.parametrize(
    "cli_args, options",
    [
        ([], {}),  # the defaults
        (["--samples", "150", "-k", "4", "--seed", "7", "--paper", "--refine-unweighted", "-g", "heat-direct"],
         {"samples": 150, "k": 4, "seed": 7, "paper": True, "refine_unweighted": True, "geodesics": "heat-direct"}),
        (["--radius", "0.12", "--area-scale", "--hypotheses", "3", "--refine", "1", "--dense-anchors", "8",
          "--orient-neighbours", "5", "--symmetry-maps", "1", "--c", "2", "--neighbourhood", "4"],
         {"radius": 0.12, "area_scale": True, "hypotheses": 3, "refine": 1, "dense_anchors": 8,
          "orient_neighbours": 5, "symmetry_maps": 1, "c": 2, "neighbourhood": 4}),
    ],
    ids=["defaults", "paper-and-more", "radius-and-more"],
)
def test_same_map_as_the_cli(cli, creature, tmp_path, cli_args, options):
    src, dst = DATA / "creature_a.off", DATA / "creature_b.off"
    out = tmp_path / "map.txt"
    base = tmp_path / "base.txt"
    subprocess.run([cli, str(src), str(dst), "-o", str(out), "--base-map", str(base), "-q", *cli_args], check=True)
    result = spectral_corr.match(*creature, **options)
    assert np.array_equal(result.map, read_map(out))
    header = [line for line in out.read_text().splitlines() if line.startswith("# options ")][0]
    assert header.split("# options ", 1)[1].removesuffix(" (--paper)") == result.options
    base_rows = np.array([line.split() for line in base.read_text().splitlines() if not line.startswith("#")])
    assert np.array_equal(base_rows[:, 0].astype(int), result.base_src)
    assert np.array_equal(base_rows[:, 1].astype(int), result.base_dst)


def test_evaluate_agrees_with_spectral_eval(eval_cli, creature, tmp_path):
    (V, F), (W, G) = creature
    # a map with errors of many sizes (the pair shares its vertex order) onto few distinct
    # vertices (one geodesic solve each)
    wrong = np.arange(len(V)) - np.arange(len(V)) % 40
    out = tmp_path / "map.txt"
    out.write_text("".join(f"{t}\n" for t in wrong))
    cli = json.loads(
        subprocess.run([eval_cli, str(DATA / "creature_a.off"), str(DATA / "creature_b.off"), str(out), "--json"],
                       capture_output=True, text=True, check=True).stdout
    )
    ev = spectral_corr.evaluate(wrong, (W, G))
    assert ev.mean > 0.01
    assert ev.points == cli["points"] == len(V)
    assert ev.mean == pytest.approx(cli["mean"], abs=1e-6)
    assert ev.median == pytest.approx(cli["median"], abs=1e-6)
    assert ev.within_005 == pytest.approx(cli["within_0.05"], abs=1e-4)
    assert ev.flipped is False and ev.symmetry_used is False
