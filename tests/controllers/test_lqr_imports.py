"""The LQR lives in ``controllers`` and its design's numpy and scipy stay out of the FMUs.

``controllers`` is packaged into the controller FMU (standard library only at
import).  Oracle: ``sys.modules`` of fresh interpreters, which see what was really
imported: importing the package loads neither numpy nor scipy, and building the
controller FMUs (the pythonfmu and the native edition, the pipeline of ``make fmu``)
never loads scipy; the design does load it, so the check is not vacuous.  The
source-level rule (imports inside the design functions only) is
``tests/test_architecture.py``'s.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

_LOADED = "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules} & {'numpy', 'scipy'})))"


def _loaded_after(code: str, cwd) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", f"import json, sys\n{code}\n{_LOADED}"],
        cwd=cwd,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return json.loads(out.splitlines()[-1])


def test_importing_the_controllers_loads_neither_numpy_nor_scipy(tmp_path):
    assert _loaded_after("import controllers, controllers.lqr, controllers.swingup", tmp_path) == []
    designed = (
        "from controllers import design_gain\nfrom furuta_model import "
        "PendulumParameters\ndesign_gain(PendulumParameters(), 0.01)"
    )
    assert _loaded_after(designed, tmp_path) == ["numpy", "scipy"]


@pytest.mark.slow
def test_building_the_controller_fmus_never_loads_scipy(tmp_path):
    code = (
        "from pathlib import Path\nfrom fmu_src.packaging.build import build_editions\n"
        f"built = build_editions(Path({str(tmp_path / 'build')!r}), "
        "['SmcAnnController.fmu', 'native/SmcAnnController.fmu'])\n"
        "assert [p.name for p in built] == ['SmcAnnController.fmu'] * 2, built"
    )
    assert "scipy" not in _loaded_after(code, tmp_path)
