"""Phones and XR headsets as pose sources: the project's own WebXR page, served with a WebSocket endpoint.

- ``source``: :class:`WebXRSource` (``--source.type webxr``), the glue to the pipeline;
- ``server``: HTTP(S) page + WebSocket on one port (token, single controller, takeover);
- ``codec``: what the page may send, validated; ``clock_sync``: device <-> server offset (min-RTT ping/pong);
- ``clutch``: hold-to-move relative motion, scale, pose-jump rejection;
- ``security``: loopback rule, token, self-signed certificate; ``announce``: URL, QR code, fingerprint;
- ``assets/``: the page (``index.html``, ``app.js`` core, ``xr.js`` WebXR adapter).

See docs/webxr.md.
"""
