"""The browser GUI (optional extra ``zora-toolbox[view]``): ``zora view MODEL``.

Headless code never imports this package. ``Session`` runs a model in a thread and
serialises access to it; ``Viewer`` serves panels generated from Property metadata and a
live 3D view with picking and dragging; ``serve`` is what ``zora view`` calls.
"""

from __future__ import annotations

import sys
import time

from zora.model import Model
from zora.view.session import Session


def serve(model: Model, *, host: str = "127.0.0.1", port: int = 8080, paused: bool = False,
          steps_per_frame: int = 1, title: str = "", lighting: str = "studio") -> int:
    """Serve ``model`` in the browser until Ctrl-C; returns the exit status."""
    from zora.view.viewer import Viewer

    session = Session(model, paused=paused, steps_per_frame=steps_per_frame)
    try:
        viewer = Viewer(session, host=host, port=port, lighting=lighting)
    except OSError as exc:
        raise OSError(f"cannot serve on {host}:{port}: {exc.strerror or exc}") from None
    session.start()
    print(f"zora view: {title or model.name} at {viewer.url} (Ctrl-C to stop)",
          file=sys.stderr, flush=True)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        session.close()
        viewer.close()
    return 0


__all__ = ["Session", "serve"]
