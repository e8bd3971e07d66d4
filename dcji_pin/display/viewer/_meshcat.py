"""meshcat's modules, imported on demand with an install hint when they are missing."""

from __future__ import annotations

import warnings
from pathlib import Path
from types import SimpleNamespace

from ...errors import ViewerError

# import name -> pip distribution, for the install hints
_PIP_NAMES = {"meshcat": "meshcat", "zmq": "pyzmq", "umsgpack": "u-msgpack-python",
              "tornado": "tornado", "IPython": "ipython", "PIL": "Pillow"}


def meshcat_modules() -> SimpleNamespace:
    """meshcat, its geometry and animation modules, umsgpack, zmq, Pinocchio's visualizer.

    Raises:
        ViewerError: a module is missing (with the pip command that installs it) or broken.
    """
    try:
        with warnings.catch_warnings():
            # meshcat 0.3.2 imports pyzmq's deprecated zmq.eventloop.ioloop: not ours to fix
            warnings.filterwarnings("ignore", message=r"zmq\.eventloop\.ioloop is deprecated",
                                    category=DeprecationWarning)
            import meshcat
        import meshcat.animation
        import meshcat.geometry
        import umsgpack
        import zmq
        from pinocchio.visualize import MeshcatVisualizer
    except ImportError as exc:
        missing = (exc.name or "meshcat").split(".")[0]
        if missing == "meshcat":
            hint = "install it with: pip install meshcat"
        else:
            hint = (f"meshcat needs it: pip install {_PIP_NAMES.get(missing, missing)} "
                    f"(or reinstall meshcat: pip install --force-reinstall meshcat)")
        raise ViewerError(missing, hint) from exc
    except Exception as exc:  # a broken install fails in many ways: say so, with the cause
        raise ViewerError("meshcat", "reinstall it: pip install --force-reinstall meshcat",
                          f"meshcat cannot be imported ({type(exc).__name__}: {exc})") from exc
    viewer_js = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    if not viewer_js.is_file():
        raise ViewerError("meshcat", "reinstall it: pip install --force-reinstall meshcat",
                          f"meshcat's viewer script {viewer_js} is missing")
    return SimpleNamespace(meshcat=meshcat, animation=meshcat.animation,
                           geometry=meshcat.geometry, umsgpack=umsgpack, zmq=zmq,
                           MeshcatVisualizer=MeshcatVisualizer, viewer_js=viewer_js)
