"""``python -m auv_formation_env.app.cli ...``: the command line."""

from . import main

raise SystemExit(main())
