"""``python -m auv_formation_env ...`` runs the ``auv-formation`` command line."""

from .app.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
