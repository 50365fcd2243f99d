"""The command-line tools, installed as the package ``quad_env_scripts`` (``pyproject.toml`` maps
this folder to it) and run as ``quad-env <command>`` (:mod:`quad_env_scripts.cli`)."""
