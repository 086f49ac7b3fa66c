"""``--help`` is written without Hydra's scan of the config groups (transfer.infra.cli_help), and says exactly what
Hydra's own ``--help`` says: the reference is Hydra itself, asked through an override of ``hydra/help`` (to the same
template), which the fast path leaves to Hydra.  (``transfer.app --help`` against ``--help hydra/help=app`` was
compared the same way by hand on 2026-12-25: the same text.)"""
import subprocess
import sys
from pathlib import Path

from transfer.infra.cli_help import app_help, config_groups, wants_fast_help

ROOT = Path(__file__).resolve().parents[1]


def _help(module: str, *args: str) -> str:
    r = subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


def _groups(text: str) -> str:
    return text.split("Config groups (choose with group=option):\n", 1)[1].split("\n\n", 1)[0]


def test_the_live_apps_help_is_hydras_own_text_and_the_apps_lists_the_same_groups():
    fast = _help("transfer.live", "--help")
    assert fast == _help("transfer.live", "--help", "hydra/help=live")  # Hydra's config loader lists the groups
    assert fast.startswith("transfer.live: learn GVFs in real time") and "port=/dev/ttyUSB0" in fast
    assert "experiment: create_multilayer, create_transfer, " in fast and "\nsim/domain: calibrated, nominal" in fast
    assert "\nhydra/launcher:" not in fast and "\nhydra/help:" not in fast
    app = _help("transfer.app", "--help")
    assert app.startswith("transfer.app: learn multilayer general value functions") and _groups(app) == _groups(fast)


def test_the_groups_are_the_folders_with_yaml_files_and_hydras_are_left_out(tmp_path):
    for f in ("config.yaml", "b/two.yaml", "b/one.yaml", "a/x/deep.yaml", "a/notes.txt", "hydra/help/h.yaml",
              "hydra/x.yaml", "empty/sub/.keep"):
        (tmp_path / f).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / f).write_text("{}\n")
    assert config_groups(tmp_path) == "a/x: deep\nb: one, two\n"
    node = {"header": "H", "footer": "F", "template": "${hydra.help.header}\n$APP_CONFIG_GROUPS\n${hydra.help.footer}"}
    text = app_help(tmp_path, node)
    assert text == "H\na/x: deep\nb: one, two\n\nF\n"


def test_only_a_plain_help_is_answered_without_hydra():
    assert wants_fast_help(["--help"]) and wants_fast_help(["experiment=smoke", "-h"])
    for argv in ([], ["experiment=smoke"], ["--help", "hydra/help=default"], ["--help", "hydra.help.header=x"],
                 ["--hydra-help"], ["--help", "--config-dir=/tmp"], ["-h", "--config-name=other"]):
        assert not wants_fast_help(argv), argv
