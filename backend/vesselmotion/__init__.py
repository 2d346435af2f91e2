"""VesselMotion: six-degree-of-freedom motions of moored vessels from one remote camera.

Data flows one way: frames -> detections -> poses -> motions -> statistics -> alarms -> API/UI.
The pure layers (``vision``, ``motion``, ``analysis``, ``criteria``, ``formats``, ``synth``)
never import web, database or queue code.
"""

__version__ = "0.1.0"
