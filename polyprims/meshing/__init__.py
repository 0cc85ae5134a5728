"""Meshing: a closed, exact triangle mesh of a shape (a primitive or a CSG tree) inside a box.

The modules follow the pipeline (see ``docs/ARCHITECTURE.md``):

- :mod:`.entry`: :func:`mesh`, the public call; a bare primitive goes to the leaf driver, a tree to the tree layer;
- :mod:`.leaf`: the leaf driver (:func:`~.leaf.mesh_leaf`), which calls the stages below on one grid and refines;
- :mod:`.grid`: node coordinates, the memory a grid needs, cap faces;
- :mod:`.squarefree`: the square-free part of a polynomial with repeated factors (exact, decimal, or within rounding);
- :mod:`.vertices`: vertices moved onto the exact surface along their grid edges;
- :mod:`.weld`: vertices on one node merged, pinches kept apart, slivers flipped;
- :mod:`.normals`: exact normals and the vertex error figures;
- :mod:`.hidden`: roots the node signs miss (hidden crossings);
- :mod:`.refine`: local refinement around what is left;
- :mod:`.csg`, :mod:`.boxes`, :mod:`.creases`, :mod:`.leafcache`: CSG trees with manifold3d booleans.
"""

from .entry import mesh

__all__ = ["mesh"]
