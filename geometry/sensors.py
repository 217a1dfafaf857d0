"""Sensor locations and the names they go by: the one owner of probe names, channel names and their maps.

The first paper measures at the palm (X1), wrist (X2), elbow (X3) and shoulder (X4) along the ISO 5349-1 hand
axes z_h (along the forearm) and y_h; its Fig. 5 reads the FE response at each location on bone (``Palm_b``) and
on muscle/tissue (``Palm_m``). Measured files name channels ``<location>.<axis>`` (``wrist.z``), the handle
acceleration ``handle.z`` being the input. The accelerometers of the experiment sit on Velcro straps over the skin,
so a measured channel is the FE muscle/tissue probe at that location.

This module is pure data (no numpy): the measurement side uses the channel names without knowing the FE model.
"""

from __future__ import annotations

#: Sensor locations of the first paper's Fig. 1, proximal last.
LOCATIONS = ("palm", "wrist", "elbow", "shoulder")
LOCATION_LABEL = {"palm": "X1", "wrist": "X2", "elbow": "X3", "shoulder": "X4"}
#: Probe tissues: ``b`` on bone, ``m`` on muscle/tissue (the paper's Fig. 5 legend).
TISSUES = ("b", "m")
TISSUE_NAME = {"b": "bone", "m": "muscle"}
#: In-plane axes (ISO 5349-1): the model's x is z_h, its y is y_h.
AXES = ("z", "y")
AXIS_COMPONENT = {"z": 0, "y": 1}

#: The input channel of a measured file (handle acceleration along z_h).
HANDLE_CHANNEL = "handle.z"


def probe_name(location: str, tissue: str) -> str:
    """FE probe name as in the paper's Fig. 5: ``Palm_b`` (on bone), ``Palm_m`` (on muscle/tissue), ..."""
    return f"{location.capitalize()}_{tissue}"


def output_name(location: str, tissue: str, axis: str) -> str:
    """Name of one FE output signal: ``Palm_b.z`` (probe and axis)."""
    return f"{probe_name(location, tissue)}.{axis}"


def channel_name(location: str, axis: str) -> str:
    """Name of one measured channel: ``wrist.z``."""
    return f"{location}.{axis}"


def channel_parts(channel: str) -> tuple[str, str]:
    """``(location, axis)`` of a channel name (the inverse of :func:`channel_name`)."""
    location, _, axis = channel.rpartition(".")
    return location, axis


#: Where the experiment strapped its response accelerometers (paper section 2.2).
RESPONSE_LOCATIONS = ("wrist", "elbow", "shoulder")
#: The measured response channels of the experiment: wrist, elbow, shoulder, z_h then y_h.
RESPONSE_CHANNELS = tuple(channel_name(loc, ax) for loc in RESPONSE_LOCATIONS for ax in AXES)
#: Every channel a hand-arm measurement file must carry.
REQUIRED_CHANNELS = (HANDLE_CHANNEL, *RESPONSE_CHANNELS)
#: Measured channel -> (FE probe, displacement component): the strapped accelerometer reads the tissue probe.
CHANNEL_PROBES = {channel_name(loc, ax): (probe_name(loc, "m"), AXIS_COMPONENT[ax])
                  for loc in RESPONSE_LOCATIONS for ax in AXES}
#: Location -> the FE probe a sensor (or a mass, strap or spring at that sensor) sits on.
LOCATION_PROBES = {loc: probe_name(loc, "m") for loc in LOCATIONS}
