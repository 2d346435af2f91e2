"""The first-run demo: a synthetic berth measured through the real pipeline.

``vesselmotion demo install`` renders a short seamless clip (cached under the data dir),
creates a demo berth, camera, vessel and alarm criteria through the repositories, submits
the clip as a recording job (the worker measures it) and starts a live stream source that
reads the clip, looped at its frame rate, from the demo camera ``/demo/stream.mjpeg``
served by the API itself: the same MJPEG path as a real camera's. ``vesselmotion demo
remove`` takes it all away again. Everything it creates is named "Demo ...".
"""
