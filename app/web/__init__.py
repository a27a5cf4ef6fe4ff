"""The web edge: the HTTP API, the feel feed and the guards of both ports.

Rule: every request is checked here before it reaches the runner; a bad one gets a clear
error and changes nothing.

- :mod:`.api`: the FastAPI app (routes, pydantic models, OpenAPI at /docs).
- :mod:`.feel`: the ``/ws/feel`` websocket.
- :mod:`.hosts`, :mod:`.connections`: the Host/Origin policy and connection limits of both
  ports.
- :mod:`.viser_guard`: the GUI's values checked as a client sent them.
- :mod:`.starting`: the page served while the kernels compile.
"""
