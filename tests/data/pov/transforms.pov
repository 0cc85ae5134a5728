// polyprims test scene: transforms in every order, matrix, declared and inverted transforms.
#version 3.7;

#declare Egg = quadric { <1, 2, 4>, <0.5, 0, 0.25>, <0, 0, 0>, -1 }
#declare Ring = torus { 1, 0.3 }
#declare T_Move = transform { rotate <10, 20, 30> translate <0.2, -0.3, 0.1> }
#declare T_Twist = transform { scale <1.5, 0.7, 1> rotate 45*y }

#declare Egg_TRS = object { Egg translate <0.3, 0, 0> rotate <30, 40, 50> scale <1.2, 0.8, 1.1> }
#declare Egg_SRT = object { Egg scale <1.2, 0.8, 1.1> rotate <30, 40, 50> translate <0.3, 0, 0> }
#declare Egg_RST = object { Egg rotate <30, 40, 50> scale <1.2, 0.8, 1.1> translate <0.3, 0, 0> }
#declare Ring_RTS = object { Ring rotate 90*x translate 0.5*y scale 0.8 }
#declare Ring_Matrix = object {
  Ring
  matrix <1, 0.3, 0,
          0, 1, 0,
          0.2, 0, 1,
          0.1, 0.2, 0.3>
}
#declare Ring_Declared = object { Ring transform T_Move transform { T_Twist } }
#declare Ring_Inverse_T = object { Ring transform T_Twist transform { T_Twist inverse } scale 1.1 }
#declare Ring_Rot_Each = object { Ring rotate 35*x rotate -20*y rotate 70*z }
#declare Ring_Rot_Vector = object { Ring rotate <35, -20, 70> }
#declare Cubic_Moved = cubic {
  <0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 1, 0, -0.5>
  sturm
  scale <1, 2, 0.5>
  rotate <0, 0, 25>
  translate <0.1, 0.2, -0.1>
}
#declare Quartic_Scaled = object { Ring scale <2, 0.5, 1.5> rotate <60, 0, 0> }
