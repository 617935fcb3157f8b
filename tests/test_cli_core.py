import json
import subprocess
import sys

from lfdkit import __version__
from lfdkit.cli import main


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"lfdkit {__version__}"


def test_example_info_validate(tmp_path, capsys):
    path = tmp_path / "ex.h5"
    assert main(["example", "-o", str(path), "-n", "2"]) == 0
    capsys.readouterr()
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["demos"] == 2 and info["tasks"] == ["pick_and_place"]
    assert info["per_demo"][0]["annotations"]["truth"] == 5
    assert main(["validate", str(path)]) == 0


def test_user_error_without_traceback(tmp_path):
    r = subprocess.run([sys.executable, "-m", "lfdkit", "info", str(tmp_path / "none.h5")],
                       capture_output=True, text=True)
    assert r.returncode == 1
    assert "no such file" in r.stderr and "Traceback" not in r.stderr
