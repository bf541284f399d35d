"""Each FMU runs its own bundled code, or refuses to run with a logged reason.

A deliberately modified build (the quadratic map returns y + 1) is loaded in the same
process as the normal build and as the host's own ``blocks``; each gives its own
answer. A tampered FMU (a bundled file edited after the build) and a foreign module
already imported under the bundle's name both make the instantiation fail.
"""
from __future__ import annotations


import json
import os
import shutil
import sys
import types
import zipfile

import pytest

from fmu_build.python_build import build_fmu, source_root
from fmu_build.host.master import CoSimError
from fmu_helpers import Fmu

Y0 = 5.0 - 0.4 * (-5.0 - 2.0) ** 2          # Q(theta_history) = -14.6 (map_history = "hold")


def manifest(fmu):
    with zipfile.ZipFile(fmu) as z:
        name = [n for n in z.namelist() if n.endswith("/MANIFEST.json")][0]
        return json.loads(z.read(name))


@pytest.fixture(scope="module")
def modified_plant(tmp_path_factory):
    root = tmp_path_factory.mktemp("src")
    for pkg in ("blocks", "systems", "fmu_build"):
        shutil.copytree(source_root() / pkg, root / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    f = root / "blocks" / "static_map.py"
    src = f.read_text()
    assert "    y[0] = p[0] + 0.5 * acc\n" in src
    f.write_text(src.replace("    y[0] = p[0] + 0.5 * acc\n", "    y[0] = p[0] + 0.5 * acc + 1.0\n"))
    return build_fmu("DelayedQuadraticMap", tmp_path_factory.mktemp("modified"), root=root)


def test_modified_build_runs_its_own_code_next_to_the_normal_one(fmu_dir, modified_plant):
    import blocks.static_map as host_map           # the host's own blocks, imported and unchanged

    normal = fmu_dir / "DelayedQuadraticMap.fmu"
    assert manifest(modified_plant)["package"] != manifest(normal)["package"]
    a = Fmu(normal, "normal").init(map_history="hold")      # y constant on [0, D)
    b = Fmu(modified_plant, "modified").init(map_history="hold")
    try:
        assert a.get("y")[0] == pytest.approx(Y0)
        assert b.get("y")[0] == pytest.approx(Y0 + 1.0)
        for k in range(20):
            for f in (a, b):
                f.slave.doStep(k * 1e-4, 1e-4)
        assert a.get("y")[0] == pytest.approx(Y0) and b.get("y")[0] == pytest.approx(Y0 + 1.0)
        assert "+ 1.0" not in open(host_map.__file__).read()
    finally:
        a.close()
        b.close()


def test_tampered_bundle_fails_at_instantiation_with_the_reason(fmu_dir, tmp_path):
    src = fmu_dir / "DelayedQuadraticMap.fmu"
    pkg = manifest(src)["package"]
    bad = tmp_path / "DelayedQuadraticMap.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.namelist():
            data = zin.read(item)
            if item == f"resources/{pkg}/blocks/static_map.py":
                data = data.replace(b"0.5 * acc", b"0.5 * acc * 2.0")
            zout.writestr(item, data)
    with pytest.raises(CoSimError) as e:
        Fmu(bad, "tampered")
    assert "fmi2Instantiate failed" in str(e.value)
    assert f"bundled file {pkg}/blocks/static_map.py differs from the one this FMU was built with" \
        in str(e.value)


def test_foreign_module_under_the_bundle_name_is_refused(fmu_dir, tmp_path):
    fmu = fmu_dir / "ExpNewtonController.fmu"
    pkg = manifest(fmu)["package"]
    Fmu(fmu, "genuine").f.close()           # the bundle is imported (as by an FMU run before)
    name = f"{pkg}.blocks.gain"
    impostor = tmp_path / "gain.py"
    impostor.write_text("# not the bundled code\n")
    saved = sys.modules.get(name)
    fake = types.ModuleType(name)
    fake.__file__ = str(impostor)
    sys.modules[name] = fake
    try:
        with pytest.raises(CoSimError) as e:
            Fmu(fmu, "shadowed")
        assert f"module {name} is already imported in this process from {impostor}" in str(e.value)
    finally:
        if saved is None:
            sys.modules.pop(name, None)
        else:
            sys.modules[name] = saved


def test_a_check_passed_in_this_process_is_made_again_after_an_edit(fmu_dir, tmp_path):
    """check_bundle does not redo a check that passed in this process unless something changed:
    a bundled file edited later (same size, its mtime put back) is refused at the next check, and
    so is a module imported under the bundle's name from elsewhere."""
    import os
    from pathlib import Path

    from fmpy import extract

    src = fmu_dir / "DelayedQuadraticMap.fmu"
    pkg = manifest(src)["package"]
    Fmu(src, "genuine").f.close()           # the bundle's own check runs in this process
    bundled = sys.modules[f"{pkg}.fmu_build.runtime.bundle_check"]
    BundleError, check_bundle = bundled.BundleError, bundled.check_bundle
    resources = str(Path(extract(str(src), str(tmp_path / "unzip"))) / "resources")
    assert check_bundle(resources, pkg)["package"] == pkg
    assert check_bundle(resources, pkg)["package"] == pkg           # passed before: not redone
    name = f"{pkg}.blocks.gain"
    impostor = tmp_path / "gain.py"
    impostor.write_text("# not the bundled code\n")
    fake = types.ModuleType(name)
    fake.__file__ = str(impostor)
    sys.modules[name] = fake
    try:
        with pytest.raises(BundleError, match=f"module {name} is already imported in this process"):
            check_bundle(resources, pkg)
    finally:
        sys.modules.pop(name, None)
    assert check_bundle(resources, pkg)["package"] == pkg
    f = Path(resources) / pkg / "blocks" / "static_map.py"
    st, data = f.stat(), f.read_bytes()
    f.write_bytes(data.replace(b"0.5 * acc", b"0.5 * acd"))
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert f.stat().st_size == st.st_size and f.stat().st_mtime_ns == st.st_mtime_ns
    with pytest.raises(BundleError, match=f"bundled file {pkg}/blocks/static_map.py differs"):
        check_bundle(resources, pkg)


def test_a_later_instance_imports_from_its_own_folder_when_the_first_is_gone(fmu_dir):
    """The master deletes an instance's extraction when it closes (fmpy and this project's master
    do); a module of the bundle imported only later, by another instance, comes from that one's
    folder."""
    fmu = fmu_dir / "DelayedQuadraticMap.fmu"
    pkg = manifest(fmu)["package"]
    first = Fmu(fmu, "first").init()
    gone = first.unzip
    first.f.close()                                  # removes its folder
    lazy = f"{pkg}.blocks.engine.layout_key"         # imported when a model is built
    saved = sys.modules.pop(lazy, None)
    try:
        second = Fmu(fmu, "second").init()           # builds its model: imports it again
        assert not os.path.exists(gone)
        where = sys.modules[lazy].__file__            # this instance's folder, or another one alive
        assert os.path.isfile(where) and not where.startswith(gone)
        second.f.close()
    finally:
        if saved is not None:
            sys.modules[lazy] = saved
