"""The CLI's error contract: one line, exit code 2, no traceback."""

import pytest

from app.commands.cli import main


def test_an_unwritable_output_folder_is_one_line_and_exit_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    code = main(["paper", "fig2", "--out", str(blocker / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert err == f"stepsafe: error: {blocker / 'out'}: Not a directory\n"


def test_unknown_command_is_a_usage_error():
    with pytest.raises(SystemExit) as exc:
        main(["frobnicate"])
    assert exc.value.code == 2
