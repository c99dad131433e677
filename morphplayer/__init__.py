"""morphplayer: retarget and morph motion between different skeletons, in real time."""

# The release; pyproject.toml's [project] version says the same
# (tests/commands/test_cli_help.py checks they agree).
__version__ = "0.1.0"
