// polyprims test scene: macros, loops, switch, arrays, comma-less coefficient lists, poly orders 2..6.
#version 3.7;

#macro Shell(R, W)
  difference { sphere { 0, R } sphere { 0, R - W } }
#end

#macro Square(A) (A * A) #end

#declare Shells = union {
  #local I = 0;
  #while (I < 3)
    object { Shell(0.5 + 0.4 * I, 0.15) translate <0.1 * I, 0, 0> }
    #local I = I + 1;
  #end
}

#declare Row = union {
  #for (K, -2, 2, 1)
    sphere { <K * 0.5, 0, 0>, 0.1 + Square(K) * 0.04 }
  #end
}

#declare Radii = array[3] { 0.8, 0.5, 0.2 }
#declare Pick = 1;
#declare Chosen =
#switch (Pick)
  #case (0)
    sphere { 0, Radii[0] }
  #break
  #range (1, 2)
    torus { Radii[0], Radii[2] rotate 90*z }
  #break
  #else
    box { -1, 1 }
#end

// comma-less list: "0 -1" is ONE coefficient (0 - 1), so the list below has 10 values.
#declare Commaless = poly { 2, <1 0 0 0 1 0 0 1 0 0 -0.5> }
#declare Order5 = poly {
  5,  // x^5 + y^4 + z^2 - 0.7xyz - 0.3
  <1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
   0, 0, 0, 0, 0, 0, 0, 0, -0.7, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0,
   0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, -0.3>
}
#declare Sparse6 = polynomial { 6, xyz(6,0,0): 1, xyz(0,6,0): 1, xyz(0,0,6): 1, xyz(2,2,0): -1.5, xyz(0,0,0): -0.5 }
#declare Sparse_Dup = polynomial { 2 xyz(2,0,0): 5 xyz(2,0,0): 1 xyz(0,2,0): 1 xyz(0,0,2): 1 xyz(0,0,0): -1 }
#ifdef (Sparse_Dup)
  #declare Was_Defined = sphere { <0.5, 0.5, 0.5>, 0.5 }
#end
#ifndef (Not_Declared)
  #declare Cond_Obj = object { Commaless scale <1, 2, 1> }
#end
#if (Pick = 1 & version >= 3.5)
  #declare If_Obj = quadric { <1, -1, 1>, <0, 0, 0>, <0, 0, 0>, -0.1 }
#elseif (Pick = 2)
  #error "wrong branch"
#else
  #error "wrong branch"
#end
