"""Input sources, each yielding time-stamped :class:`~uttg_collect.sources.base.Sample` objects:

- ``scripted``: virtual operator solving ALOHA transfer cube / Franka pick (the default, no hardware)
- ``replay``: recorded streams (.npz or a LeRobot dataset's action column) as operator input
- ``pose_stream``: UDP JSON pose datagrams from a headset/tracker (schema in ``pose_codec``)
- ``webxr``: phones and XR headsets through the project's own WebXR page (device time stamps, clutch)
- ``leader``: any LeRobot ``Teleoperator`` (leader arm) polled on its own thread

This package is the only one that opens sockets and devices. Configs: ``configs``; construction:
``uttg_collect.pipeline.source_factory.build_source``.
"""
