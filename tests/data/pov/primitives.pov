// polyprims test scene: the primitives that are polynomial solids, made into poly-family shapes.
#version 3.7;
#declare P_Sphere = sphere { <0.2, -0.1, 0.3>, 0.9 }
#declare P_Box = box { <0.5, -0.7, 0.9>, <-0.8, 0.6, -0.4> }
#declare P_Cylinder = cylinder { <-0.5, -1, 0.2>, <0.6, 1.1, -0.3>, 0.45 }
#declare P_Cylinder_Open = cylinder { <-0.5, -1, 0.2>, <0.6, 1.1, -0.3>, 0.45 open }
#declare P_Cone = cone { <0, -1, 0>, 0.9, <0.3, 1, 0.2>, 0.2 }
#declare P_Cone_Tip = cone { <0.4, 1, 0>, 0, <-0.2, -1, 0.1>, 0.7 }
#declare P_Torus = torus { 1.1, 0.4 sturm }
#declare P_Plane = plane { <1, 2, -0.5>, 0.3 }
#declare P_Quadric = quadric { <1, 1, -1>, <0, 0, 0>, <0, 0, 0>, -0.2 }
#declare P_Cubic = cubic { <0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, -0.2> }
