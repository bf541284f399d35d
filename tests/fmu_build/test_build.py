"""Building: import rewriting, bundles, model descriptions, fmpy validation."""
from __future__ import annotations

import ast
import json
import zipfile

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmu_build.python_build import BuildError, package_name, rewrite_imports
from fmu_build.runtime.builtin import model_names

ALL = model_names(2)


def test_rewrite_imports_points_project_imports_at_the_bundle():
    src = ("from blocks import Diagram\n"
           "from blocks.engine.simulator import Simulator as S\n"
           "import systems.params.scalar\n"
           "import blocks as b, numpy\n"
           "from . import models\n"
           "from ..diagram import X\n"
           "import blocksy\n"
           "    from systems.algorithms.khv_scalar import khv_controller  # indented\n".replace("    from", "if 1:\n    from"))
    out = rewrite_imports(src, "ptes_x_1")
    assert "from ptes_x_1.blocks import Diagram" in out
    assert "from ptes_x_1.blocks.engine.simulator import Simulator as S" in out
    assert "import ptes_x_1.systems.params.scalar; from ptes_x_1 import systems" in out
    assert "import ptes_x_1.blocks as b; import numpy" in out
    assert "from . import models" in out and "from ..diagram import X" in out
    assert "import blocksy" in out
    assert "    from ptes_x_1.systems.algorithms.khv_scalar import khv_controller  # indented" in out
    ast.parse(out)


def test_rewrite_imports_rejects_what_it_cannot_rewrite():
    with pytest.raises(BuildError, match="multi-line"):
        rewrite_imports("import blocks, \\\n    systems\n", "p")


def test_every_fmu_validates_with_fmpy(fmu_dir):
    for name in ALL:
        assert validate_fmu(str(fmu_dir / f"{name}.fmu")) == [], name


def test_bundles_have_unique_module_names_and_no_unrewritten_imports(fmu_dir):
    modules = set()
    for name in ALL:
        with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
            module = z.read("resources/slavemodule.txt").decode().strip()
            modules.add(module)
            manifest = json.loads(z.read(f"resources/{module[:-4]}/MANIFEST.json"))
            assert module == f"{manifest['package']}_fmu"
            assert manifest["package"] == package_name(name, manifest["hash"])
            pkg = manifest["package"]
            for rel in manifest["files"]:
                src = z.read(f"resources/{pkg}/{rel}").decode()
                for node in ast.walk(ast.parse(src)):
                    if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                        assert node.module.split(".")[0] not in ("blocks", "systems", "fmu_build"), rel
            assert {"blocks/engine/simulator.py", "systems/algorithms/khv_scalar.py",
                    "fmu_build/runtime/slave.py"} <= set(manifest["files"])
    assert len(modules) == len(ALL)


def _vars(md):
    return {v.name: v for v in md.modelVariables}


def test_scalar_controller_description(fmu_dir):
    md = read_model_description(str(fmu_dir / "PTESController.fmu"))
    v = _vars(md)
    assert [n for n, x in v.items() if x.causality == "input"] == ["y"]
    assert [n for n, x in v.items() if x.causality == "output"] == ["theta", "theta_hat", "z", "Gamma", "H_hat"]
    params = {n for n, x in v.items() if x.causality == "parameter"}
    assert params == {"T_star", "D", "a", "omega", "zeta0_1", "zeta0_2", "xi0_1", "xi0_2", "theta0", "z0",
                      "Gamma0", "start_delay", "theta_min", "theta_max", "dt", "input_mode", "master_order",
                      "washout", "omega_h", "G1_gain", "G1_phase", "G2_gain", "G2_phase"}
    # the variables added after the first release come last: earlier value references stay
    assert list(v)[-7:] == ["master_order", "washout", "omega_h", "G1_gain", "G1_phase", "G2_gain", "G2_phase"]
    for n in params - {"input_mode", "master_order", "omega_h"}:
        assert v[n].description and v[n].unit and v[n].start is not None, n
    assert v["omega"].unit == "rad/s" and v["T_star"].unit == "s" and v["dt"].unit == "s"
    assert float(v["T_star"].start) == 40.0 and float(v["theta0"].start) == -5.0
    assert float(v["Gamma0"].start) == -0.9 and v["input_mode"].start == "extrapolate"
    ex = md.defaultExperiment
    assert (float(ex.startTime), float(ex.stopTime), float(ex.stepSize)) == (0.0, 100.0, 1e-4)
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canHandleVariableCommunicationStepSize
    assert all(u.dependencies == [] for u in md.outputs)
    assert len(md.initialUnknowns) == 5


def test_plants_and_multivariable_names(fmu_dir):
    md = read_model_description(str(fmu_dir / "DelayedQuadraticMap.fmu"))
    v = _vars(md)
    assert float(v["theta_history"].start) == -5.0 and float(v["D"].start) == 5.0
    assert v["map_history"].start == "paper" and float(v["a"].start) == 0.5
    assert [u.variable.name for u in md.outputs] == ["y"]
    assert [d.name for d in md.outputs[0].dependencies] == ["theta"]
    mv = _vars(read_model_description(str(fmu_dir / "PTESController_n2.fmu")))
    assert {"theta[1]", "theta[2]", "theta_hat[2]", "Gamma[1,2]", "H_hat[2,2]", "y"} <= set(mv)
    assert float(mv["Gamma0[1,1]"].start) == -0.01 and float(mv["Gamma0[2,2]"].start) == -0.005
    assert float(mv["T_star"].start) == 30.0 and float(mv["theta0[2]"].start) == 2.0
    mp = _vars(read_model_description(str(fmu_dir / "DelayedQuadraticMap_n2.fmu")))
    assert float(mp["H_star[2,2]"].start) == -4.0 and float(mp["D"].start) == 0.0
    assert [n for n, x in mp.items() if x.causality == "input"] == ["theta[1]", "theta[2]"]
    ex = _vars(read_model_description(str(fmu_dir / "ExpNewtonController.fmu")))
    assert {"c", "K", "w_r", "y", "theta", "Gamma"} <= set(ex)
    assert float(ex["w_r"].start) == 0.02


def test_build_into_a_relative_folder(tmp_path, monkeypatch):
    """`ptes demo --out out` passes a relative folder; the builder runs elsewhere."""
    from fmu_build.python_build import build_fmu

    monkeypatch.chdir(tmp_path)
    path = build_fmu("DelayedQuadraticMap", "rel_out")
    assert path.is_file() and path == (tmp_path / "rel_out" / "DelayedQuadraticMap.fmu")
