"""Live viewers for ``locomimic-play``: a browser viewer on viser (:mod:`.web`, the ``viewer`` extra) and
MuJoCo's native window (:mod:`.native`). They read the sim state and set :class:`PlayControls`; the play
loop (:func:`watch`) steps the env. See docs/viewer.md."""

from locomimic.utils.lazy import lazy_attributes

__getattr__, __dir__ = lazy_attributes(__name__, {
    "VIEWERS": "launch", "check_viewer": "launch", "open_viewer": "launch",
    "PlayControls": "loop", "watch": "loop",
    "WebViewer": "web", "NativeViewer": "native",
})
