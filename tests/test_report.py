"""humoc report: self-contained pages of ik + analyze and sts folders, checked in Python and
in headless Chromium (skipped when no Chromium is installed)."""

import http.server
import json
import re
import shutil
import subprocess
import threading

import numpy as np
import pytest

from humoc.cli.main import main
from humoc.mocap import load_trial, read_storage
from humoc.mocap.synthetic import write_synthetic_trial
from humoc.report import build_report, find_result_folders

JSON_BLOCK = re.compile(r'<script type="application/json" id="([^"]+)">(.*?)</script>', re.S)


@pytest.fixture(scope="module")
def gait_folder(tmp_path_factory):
    """The synthetic trial, humoc ik (with the static trial) and humoc analyze on it."""
    root = tmp_path_factory.mktemp("gait")
    files = write_synthetic_trial(root / "synthetic")
    ik = ["ik", str(files["walk"]), "--static", str(files["static"]), "--sex", "male"]
    assert main([*ik, "--out", str(root / "ik"), "--quiet"]) == 0
    assert main(["analyze", str(root / "ik"), "--out", str(root / "analyze"), "--quiet"]) == 0
    return root


@pytest.fixture(scope="module")
def gait_page(gait_folder):
    assert main(["report", str(gait_folder), "--quiet"]) == 0
    return (gait_folder / "report.html").read_text()


@pytest.fixture(scope="module")
def sts_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sts")
    assert main(["sts", "--level", "unimpaired", "--out", str(folder), "--force", "--quiet"]) == 0
    return folder


@pytest.fixture(scope="module")
def sts_page(sts_folder):
    return build_report([sts_folder])


def _blocks(page: str) -> dict:
    return {name: json.loads(text) for name, text in JSON_BLOCK.findall(page)}


def _assert_self_contained(page: str):
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", page, re.I)
    assert "url(http" not in page and "@import" not in page
    assert "<script src" not in page and "<link" not in page


def test_humoc_ik_on_the_synthetic_trial_recovers_its_joint_angles(gait_folder):
    fitted = read_storage(gait_folder / "ik" / "ik.mot")
    truth = read_storage(gait_folder / "synthetic" / "walk_truth.mot")
    rotations = [name for name in truth.columns if "_rot" in name]
    error = np.array([fitted.columns[n] - truth.columns[n] for n in rotations])  # degrees
    # model scaled from the static trial, 1 mm noise, gaps, 6 Hz low-pass: about 1 deg RMS
    assert np.sqrt(np.mean(error**2)) < 1.5
    assert np.abs(error).max() < 7.0
    for axis in "XYZ":
        name = f"pelvis_trans{axis}"
        assert np.abs(fitted.columns[name] - truth.columns[name]).max() < 0.02


def test_gait_page_sections_and_embedded_data(gait_folder, gait_page):
    _assert_self_contained(gait_page)
    for title in (
        "Inverse kinematics",
        "Joint angles",
        "Joint velocities",
        "Motion (3D stick figure)",
        "Ground reaction forces",
        "Marker residuals",
        "Gait parameters (Table 5.5)",
        "Residual orbital energies (Table 5.6)",
        "Fig. 5.15",
        "Fig. 5.17",
    ):
        assert title in gait_page, title
    assert "no humoc sts results here" in gait_page
    assert "no humoc reconstruct results here" in gait_page
    assert gait_page.count('src="data:image/png;base64,') >= 5
    analysis = json.loads((gait_folder / "analyze" / "results.json").read_text())
    velocity = analysis["gait_parameters"]["gait_velocity_m_s"]
    assert f"<td>{velocity:.4g}</td>" in gait_page
    assert velocity == pytest.approx(1.2, rel=0.03)

    blocks = _blocks(gait_page)
    assert len(blocks) == 1
    data = next(iter(blocks.values()))
    n_points = len(data["names"])
    assert len(data["frames"]) == len(data["time"]) and len(data["frames"][0]) == 3 * n_points
    assert all(0 <= i < n_points and 0 <= j < n_points for i, j in data["edges"])
    # the pelvis origin is the pelvis translation of ik.mot
    motion = read_storage(gait_folder / "ik" / "ik.mot")
    pelvis = data["names"].index("pelvis")
    frame = np.array(data["frames"][10][3 * pelvis : 3 * pelvis + 3])
    expected = [motion.columns[f"pelvis_trans{a}"][10] for a in "XYZ"]
    np.testing.assert_allclose(frame, expected, atol=1e-4)
    # the heels stand on the floor in stance and the measured markers come along
    heel = data["names"].index("heel_left")
    heel_z = np.array([f[3 * heel + 2] for f in data["frames"]])
    assert -0.02 < heel_z.min() < 0.02
    assert len(data["extra"]["names"]) == 39 and len(data["extra"]["frames"]) == len(data["time"])


def test_sts_page_sections_and_motion(sts_folder, sts_page):
    _assert_self_contained(sts_page)
    for title in (
        "Sit-to-stand",
        "solver summary",
        "Phase durations beside the thesis",
        "Joint angles",
        "Joint torques",
        "Joint velocities",
        "Sit-to-stand motions",
    ):
        assert title in sts_page, title
    assert "no humoc ik results here" in sts_page
    blocks = _blocks(sts_page)
    assert len(blocks) == 1
    data = next(iter(blocks.values()))
    results = json.loads((sts_folder / "results.json").read_text())
    height = results["cases"][0]["subject"]["height_m"]
    vertex = data["names"].index("vertex")
    z = np.array([f[3 * vertex + 2] for f in data["frames"]])
    # seated at the start, upright at the end: the vertex rises by a good part of a thigh
    assert z[-1] == pytest.approx(height, rel=0.1)
    assert z[-1] - z[0] > 0.25


def test_report_command_inputs(tmp_path, capsys):
    models = tmp_path / "models"
    models.mkdir()
    entry = {"kind": "sts2d", "name": "m", "n_dof": 8, "total_mass_kg": 75.0, "biomod": "m.bioMod"}
    (models / "results.json").write_text(json.dumps({"command": "model", "model": entry}))
    page = tmp_path / "a.html"
    assert main(["report", str(models), "--out", str(page)]) == 0
    assert "report:" in capsys.readouterr().out
    assert "<td>sts2d</td><td>m</td><td>8</td><td>75</td>" in page.read_text()
    assert main(["report", str(models), "--out", str(page)]) == 0  # its own page: replaced
    other = tmp_path / "mine.html"
    other.write_text("<p>my notes</p>")
    assert main(["report", str(models), "--out", str(other)]) == 2
    assert "not a humoc report" in capsys.readouterr().err
    assert other.read_text() == "<p>my notes</p>"
    assert main(["report", str(models), "--out", str(other), "--force"]) == 0
    assert main(["report", str(tmp_path / "absent")]) == 2
    (tmp_path / "empty").mkdir()
    assert main(["report", str(tmp_path / "empty")]) == 2
    assert "no results.json" in capsys.readouterr().err
    future = tmp_path / "future"
    future.mkdir()
    (future / "results.json").write_text(json.dumps({"command": "teleport"}))
    assert [e.command for e in find_result_folders([future])] == ["teleport"]
    assert "no report section for &#x27;teleport&#x27;" in build_report([future])
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "results.json").write_text("{not json")
    assert main(["report", str(broken)]) == 2


# --- headless Chromium -----------------------------------------------------------------------


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture(scope="module")
def served(gait_folder, gait_page, sts_folder):
    (sts_folder / "report.html").write_text(build_report([sts_folder]))
    folders = {"gait": gait_folder, "sts": sts_folder}

    class Handler(http.server.SimpleHTTPRequestHandler):
        def translate_path(self, path):
            name, _, rest = path.lstrip("/").partition("/")
            return str(folders[name] / rest) if name in folders else "/nonexistent"

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()


def _run_chromium(*arguments) -> subprocess.CompletedProcess:
    command = [
        _chromium(),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        "--disable-extensions",
        "--virtual-time-budget=3000",
        *arguments,
    ]
    return subprocess.run(command, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("page", ["gait", "sts"])
def test_page_in_headless_chromium(served, page, tmp_path):
    if _chromium() is None:
        pytest.skip("no Chromium found (install Debian's chromium package to run this test)")
    url = f"{served}/{page}/report.html"
    dom = _run_chromium("--dump-dom", url).stdout
    assert "<main>" in dom, "Chromium returned no page"
    errors = re.search(r'<pre id="script-errors"[^>]*>(.*?)</pre>', dom, re.S)
    assert errors is not None and errors.group(1).strip() == "", errors and errors.group(1)
    assert "<title>humoc report</title>" in dom  # the error trap renames the page
    players = re.search(r'data-players="(\d+)"', dom)
    assert players is not None and int(players.group(1)) >= 1
    played = [int(f) for f in re.findall(r'class="player"[^>]*data-played="(\d+)"', dom)]
    assert len(played) == int(players.group(1)) and all(f > 0 for f in played), played
    shot = tmp_path / f"{page}.png"
    _run_chromium("--window-size=1280,2000", f"--screenshot={shot}", url)
    assert shot.is_file() and shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image

    pixels = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert pixels.std() > 10.0  # not a blank page


def test_analyze_of_a_trial_file_animates_its_markers(gait_folder, tmp_path):
    walk = gait_folder / "synthetic" / "walk.c3d"
    assert main(["analyze", str(walk), "--out", str(tmp_path / "analyze"), "--quiet"]) == 0
    page = build_report([tmp_path / "analyze"])
    _assert_self_contained(page)
    assert "Motion (markers)" in page and "Gait parameters (Table 5.5)" in page
    (data,) = _blocks(page).values()
    trial = load_trial(walk)
    assert data["names"] == list(trial.markers.labels) and data["edges"] == []
    first = np.array(data["frames"][0], dtype=float)  # null (a gap) -> nan
    np.testing.assert_allclose(first, trial.markers.positions_m[0].ravel(), atol=1e-4)
