"""Python client of formation-server: REST (standard library only) and the
JSON WebSocket stream (python3-websockets). See clients/python/README.md.

    from formation_client import Client
    client = Client("http://127.0.0.1:8080")
    run = client.simulate({...})
"""
from .client import Client
from .complexes import from_complex, to_complex, to_complexes
from .errors import FormationError

__all__ = ["Client", "FormationError", "Stream", "to_complex", "to_complexes", "from_complex"]
__version__ = "0.1.0"


def __getattr__(name):
    # Stream needs websockets; importing it lazily keeps REST-only use
    # (and `formation transform ...`) free of third-party packages.
    if name == "Stream":
        from .stream import Stream
        return Stream
    raise AttributeError("module %r has no attribute %r" % (__name__, name))
