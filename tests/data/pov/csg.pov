// polyprims test scene: nested CSG with inverse, difference with several operands, clipped_by, bounded_by.
#version 3.7;

#declare Ball = sphere { <0, 0, 0>, 1 }
#declare Slab = intersection { plane { y, 0.5 } plane { -y, 0.5 } }

#declare Diff_Many = difference {
  box { <-1, -1, -1>, <1, 1, 1> }
  sphere { <1, 1, 1>, 0.8 }
  cylinder { <-2, 0, 0>, <2, 0, 0>, 0.4 }
  torus { 0.9, 0.2 rotate 90*x }
}
#declare Nested_Inverse = union {
  intersection {
    object { Ball scale 1.2 }
    object { Slab inverse }
  }
  difference {
    sphere { 0, 0.6 }
    sphere { 0, 0.3 inverse }
    inverse
  }
  scale <1, 0.9, 1.1>
}
#declare Clipped_Torus = torus {
  1, 0.35
  clipped_by { plane { x, 0.2 } }
  clipped_by { sphere { <0, 0, 1>, 1.2 } }
  rotate 20*z
}
#declare Clipped_Bounded = quartic {
  // a squared sphere minus a bit: (x^2+y^2+z^2)^2 - 1
  <1, 0, 0, 0, 2, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0,
   1, 0, 0, 0, 2, 0, 0, 0, 0, 0, 1, 0, 0, 0, -1>
  bounded_by { box { -1.1, 1.1 } }
  clipped_by { bounded_by }
  translate 0.2*x
}
#declare Merge_Inv = merge {
  cone { <0, -1, 0>, 1, <0, 1, 0>, 0.2 }
  cone { <0, -1, 0>, 0.1, <0.5, 1.2, 0.3>, 0.6 open }
  object { Ball inverse translate 3*x }
  inverse
}
#declare Intersection_3 = intersection {
  sphere { 0, 1.3 }
  box { -1, 1 rotate <20, 30, 0> }
  plane { <1, 1, 1>, 0.3 inverse }
}
