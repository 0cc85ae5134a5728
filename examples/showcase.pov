// polyprims showcase: POV-Ray's algebraic primitives, written for this project.
//
// Every poly-family form appears: quartic, poly (order 6), cubic, quadric, the sparse polynomial {} and
// plane; with transforms in several orders, a difference, an intersection and plain colours.
// `make demo` imports it into Blender with the add-on; POV-Ray renders it directly:
//     povray +Iexamples/showcase.pov +Oout/showcase-povray.png +W640 +H360 +A
// Coordinates are POV-Ray's: left-handed, y up.

#version 3.7;

global_settings { assumed_gamma 1.0 }

camera {
    location <0, 3.4, -7.6>
    look_at <0, 0.1, 0.3>
    angle 58
}

light_source { <-6, 10, -8> color rgb 1.0 }
light_source { <7, 5, -4> color rgb 0.45 }
background { color rgb <0.78, 0.84, 0.92> }

// Torus, major radius 1, minor radius 0.4, around the y axis:
// (x^2 + y^2 + z^2 + 0.84)^2 - 4 (x^2 + z^2) = 0, written out as the 35 quartic coefficients.
#declare Torus = quartic {
    <1, 0, 0, 0, 2, 0, 0, 2, 0, -2.32,
     0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
     1, 0, 0, 2, 0, 1.68, 0, 0, 0, 0,
     1, 0, -2.32, 0, 0.7056>
    sturm
    bounded_by { box { <-1.45, -0.45, -1.45>, <1.45, 0.45, 1.45> } }
}

// Heart, a sextic: (x^2 + y^2 + 2.25 z^2 - 1)^3 - x^2 y^3 - 0.1125 z^2 y^3 = 0 (84 poly coefficients).
#declare Heart = poly {
    6,
    <1, 0, 0, 0, 3, 0, 0, 6.75, 0, -3, 0, 0,
     0, 0, 0, 0, 0, 0, 0, 0, 3, 0, -1, 13.5,
     0, -6, 0, 0, 0, 0, 15.1875, 0, -13.5, 0, 3, 0,
     0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
     0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 6.75,
     0, -3, 0, -0.1125, 0, 0, 15.1875, 0, -13.5, 0, 3, 0,
     0, 0, 0, 0, 0, 11.390625, 0, -15.1875, 0, 6.75, 0, -1>
    bounded_by { box { <-1.3, -1.1, -0.8>, <1.3, 1.35, 0.8> } }
}

// A unit ball drilled along all three axes: a quadric sphere minus three quadric cylinders of radius 0.45.
#declare DrilledBall = difference {
    quadric { <1, 1, 1>, <0, 0, 0>, <0, 0, 0>, -1 }
    quadric { <1, 0, 1>, <0, 0, 0>, <0, 0, 0>, -0.2025 }
    quadric { <0, 1, 1>, <0, 0, 0>, <0, 0, 0>, -0.2025 }
    quadric { <1, 1, 0>, <0, 0, 0>, <0, 0, 0>, -0.2025 }
    bounded_by { box { <-1.05, -1.05, -1.05>, <1.05, 1.05, 1.05> } }
}

// A ball whose top is carved by the monkey saddle y = x^3 - 3 x z^2: cubic {} intersected with a quadric.
#declare SaddleBall = intersection {
    cubic { <-1, 0, 0, 0, 0, 0, 0, 3, 0, 0,
              0, 0, 0, 0, 0, 1, 0, 0, 0, 0> }
    quadric { <1, 1, 1>, <0, 0, 0>, <0, 0, 0>, -1 }
    bounded_by { box { <-1.05, -1.05, -1.05>, <1.05, 1.05, 1.05> } }
}

// The tanglecube x^4 - 5x^2 + y^4 - 5y^2 + z^4 - 5z^2 + 11.8 = 0 in the sparse polynomial {} form.
#declare Tanglecube = polynomial {
    4,
    xyz(4, 0, 0): 1, xyz(2, 0, 0): -5,
    xyz(0, 4, 0): 1, xyz(0, 2, 0): -5,
    xyz(0, 0, 4): 1, xyz(0, 0, 2): -5,
    xyz(0, 0, 0): 11.8
    bounded_by { box { <-2.4, -2.4, -2.4>, <2.4, 2.4, 2.4> } }
}

// The floor: the half-space below y = -1, cut to a slab by a box.
#declare Floor = plane {
    <0, 2, 0>, -1
    clipped_by { box { <-5, -1.4, -3.6>, <5, -0.6, 3.6> } }
}

object { Torus rotate <70, 0, 25> translate <-2.75, 0.25, 0.9> pigment { color rgb <0.95, 0.55, 0.12> } }
object { Heart scale 0.95 rotate <0, -15, 0> translate <0, 0.35, 1.7> pigment { color rgb <0.85, 0.1, 0.16> } }
object { DrilledBall rotate <30, 40, 0> translate <2.75, 0.05, 0.9> pigment { color rgb <0.15, 0.38, 0.85> } }
object { SaddleBall scale 0.9 rotate <0, 25, 0> translate <-1.35, -0.1, -1.45> pigment { color rgb <0.2, 0.7, 0.3> } }
object { Tanglecube scale 0.36 rotate <20, 30, 0> translate <1.35, -0.15, -1.45> pigment { color rgb <0.55, 0.25, 0.75> } }
object { Floor pigment { color rgb <0.7, 0.7, 0.68> } }
