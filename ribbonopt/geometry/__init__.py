"""Geometry of the plate chain without dynamics: deck coordinates, handrail posts, which
handrail members an actuator's tension runs along, and the names of the parameters the
model is built over. Pure numpy, below both ``problem`` (which checks a layout while
loading) and ``model`` (which builds the dynamics on it)."""
