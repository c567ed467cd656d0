"""The triple-octahedron variable-geometry truss (kind `vgt`): all inverse-kinematics solutions, tracking, FK."""
