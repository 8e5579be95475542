"""Interoperability: the bridge, the sampled plant, the controller and the loops as
python-control ``StateSpace`` objects (optional extra ``control``), and as MATLAB
``.mat`` files of the same matrices."""
