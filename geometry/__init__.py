"""Geometry: anthropometry (Table 1) -> anatomy -> the 2D layout of the hand-arm with its sensors -> gmsh mesh.

- :mod:`~handarm.geometry.anthropometry`: the body measurements (Table 1 rows or a user's file);
- :mod:`~handarm.geometry.anatomy`: bone, joint and trunk dimensions that Table 1 does not give, with sources;
- :mod:`~handarm.geometry.segments`: positions along the limb segments' bone axes;
- :mod:`~handarm.geometry.trunk`: the trunk block and each segment's out-of-plane thickness;
- :mod:`~handarm.geometry.polygons`: plane polygons (numpy only);
- :mod:`~handarm.geometry.sensors`: the one owner of sensor locations, probe and channel names;
- :mod:`~handarm.geometry.layout`: named material regions, sensor points and boundary edges;
- :mod:`~handarm.geometry.arm`: the gmsh builder (every physical group named) and the default mesh sizes.
"""
