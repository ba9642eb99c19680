"""The guidance runs where the simulator cannot be imported (docs/architecture.md): ``formation
guide`` flies the default mission against ``formation sitl`` from a Python in which ``import
jsbsim`` and ``import rerun`` fail, and a guide process imports no module of ``aircraft`` and
of ``sitl`` only the command-line dispatcher (``python -X importtime`` lists what it loads);
``formation parm`` writes a parameter file there too."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from helpers import REPO_ROOT, short_mission

#: Packages a guide process must do without (the `sim` extra and the simulator itself).
SIMULATOR_PACKAGES = ("jsbsim", "rerun")


def blocked_environment(tmp_path: Path) -> dict[str, str]:
    """An environment whose Python cannot import jsbsim or rerun: a package of each name,
    first on the path, that raises what importing an uninstalled one raises."""
    blockers = tmp_path / "blockers"
    for name in SIMULATOR_PACKAGES:
        (blockers / name).mkdir(parents=True)
        (blockers / name / "__init__.py").write_text(f"raise ModuleNotFoundError(\"No module named '{name}'\", "
                                                     f"name='{name}')\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(blockers), str(REPO_ROOT), env.get("PYTHONPATH", "")])
    return env


def bridge_port(bridge: subprocess.Popen, port_file: Path) -> int:
    """The UDP port the bridge bound, once it has written it (it trims its aircraft first)."""
    deadline = time.monotonic() + 60.0
    while not (port_file.exists() and port_file.read_text().endswith("\n")):
        assert bridge.poll() is None, "the bridge exited before it bound its port"
        assert time.monotonic() < deadline, "the bridge did not bind its port within 60 s"
        time.sleep(0.05)
    return int(port_file.read_text())


def test_the_blocked_environment_cannot_import_the_simulator(tmp_path):
    env = blocked_environment(tmp_path)
    for name in SIMULATOR_PACKAGES:
        probe = subprocess.run([sys.executable, "-c", f"import {name}"], env=env, capture_output=True, text=True,
                               check=False)
        assert probe.returncode == 1 and f"ModuleNotFoundError: No module named '{name}'" in probe.stderr


def test_formation_guide_flies_the_default_mission_without_jsbsim_or_rerun(tmp_path):
    mission = short_mission(tmp_path, "circle_c172p", 20.0)
    port_file = tmp_path / "bridge.port"
    bridge = subprocess.Popen([sys.executable, "-m", "sitl.cli", "sitl", str(mission), "--bind", "127.0.0.1:0",
                               "--port-file", str(port_file), "--out", str(tmp_path / "bridge")],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=REPO_ROOT)
    try:
        port = bridge_port(bridge, port_file)
        guide = subprocess.run(
            [sys.executable, "-X", "importtime", "-m", "sitl.cli", "guide", str(mission),
             "--connect", f"udpout:127.0.0.1:{port}", "--out", str(tmp_path / "guide")],
            env=blocked_environment(tmp_path), capture_output=True, text=True, timeout=300, check=False)
        bridge.wait(timeout=60)
    finally:
        bridge.kill()
        bridge.wait()
    assert guide.returncode == 0, guide.stderr[-2000:]
    result = json.loads((tmp_path / "guide" / "guidance.json").read_text())
    assert result["ticks"] == 200 and not result["lost_contact"]  # 20 s at the mission's 10 Hz guidance ([rates])
    loaded = {line.split("|")[-1].strip() for line in guide.stderr.splitlines() if line.startswith("import time:")}
    assert {"guidance.guide.client", "guidance.law.tracker", "pymavlink"} <= loaded  # what flew
    ours = {m for m in loaded if m.split(".")[0] in ("aircraft", "sitl")}
    assert ours == {"sitl", "sitl.cli"}, sorted(ours)  # the package and its dispatcher, nothing else
    assert not {m for m in loaded if m.split(".")[0] in SIMULATOR_PACKAGES}


def test_a_simulator_command_without_the_simulator_says_which_extra_to_install(tmp_path):
    for command in ("validate", "sitl", "run"):
        result = subprocess.run([sys.executable, "-m", "sitl.cli", command, str(REPO_ROOT / "missions" /
                                 "circle_c172p.toml")], env=blocked_environment(tmp_path / command),
                                capture_output=True, text=True, timeout=60, check=False)
        assert result.returncode == 2, result.stderr
        assert result.stderr.strip() == (f"formation {command} needs jsbsim, which is not installed: "
                                         "pip install 'formation[sim]'")


def test_formation_parm_writes_a_parameter_file_without_jsbsim_or_rerun(tmp_path):
    mission = REPO_ROOT / "missions" / "circle_c172p.toml"
    result = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "sitl.cli", "parm", str(mission), "--vehicle", "left"],
        env=blocked_environment(tmp_path), capture_output=True, text=True, timeout=60, check=False, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "\nSYSID_THISMAV 2\n" in result.stdout
    loaded = {line.split("|")[-1].strip() for line in result.stderr.splitlines() if line.startswith("import time:")}
    assert "guidance.parameters.arduplane" in loaded
    assert {m for m in loaded if m.split(".")[0] in ("aircraft", "sitl")} == {"sitl", "sitl.cli"}
