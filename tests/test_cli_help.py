"""``--help`` is written without Hydra's scan of the config groups (transfer.infra.cli_help), and says exactly what
Hydra's own ``--help`` says: the reference is Hydra itself, asked through an override of ``hydra/help`` (to the same
template), which the fast path leaves to Hydra."""
import subprocess
import sys
from pathlib import Path

from transfer.infra.cli_help import app_help, config_groups, wants_fast_help

ROOT = Path(__file__).resolve().parents[1]


def _help(*args: str) -> str:
    r = subprocess.run([sys.executable, "-m", "transfer.app", *args], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


def test_the_apps_help_is_hydras_own_text():
    fast = _help("--help")
    assert fast == _help("--help", "hydra/help=app")  # Hydra's config loader lists the groups
    assert "experiment: create_multilayer, create_transfer, " in fast and "\nsim/domain: calibrated, nominal" in fast
    assert "\nhydra/launcher:" not in fast and "\nhydra/help:" not in fast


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
