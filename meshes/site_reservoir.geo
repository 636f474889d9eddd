// A 3-D "site": a reservoir with an irregular bed and a sloped bank, z up.
// OpenCASCADE kernel. SI units (m, degrees).
//
// x runs along the reservoir (0..L), y across it (0..W), z up; the top of the
// domain is the plane z = Z_top (open atmosphere). At the x = 0 end the ground
// comes down from the top as a bank sloping at about bank_angle into the
// reservoir (a landslide would run down it); beyond its toe the bed is
// irregular: its height varies along x (a bump and a trough) and across y.
// The still-water level z = water_level is not a boundary; the elements are
// refined in a band around it.
//
// The solid is lofted (ThruSections) through n_sec cross-section wires in the
// planes y = const. Every wire has the same four edges, so the loft gives one
// surface per edge kind:
//
//   (0,Z_top) +------------- top ---------------+ (L,Z_top)
//              \                                |
//          bank \                               | far_end
//                \__      bed      ___          |
//           (toe)   \_____/   \___/   \_________+ (L, z_end)
//
// plus the two flat caps y = 0 and y = W.
//
// Boundary tags (Physical Surfaces): top, bank, bed, side_front (y = 0),
// side_back (y = W), far_end (x = L). Cells (Physical Volume): fluid.
// The ONELAB names ("Site reservoir/...") are unique to this file: gmsh keeps
// DefineConstant values for the whole process, so a name shared with another
// .geo file would carry that file's value over.

SetFactory("OpenCASCADE");

DefineConstant[
  L           = {6.0,  Name "Site reservoir/L: reservoir length (m)"},
  W           = {3.0,  Name "Site reservoir/W: reservoir width (m)"},
  Z_top       = {1.2,  Name "Site reservoir/Z_top: top of the domain (m)"},
  water_level = {0.8,  Name "Site reservoir/water_level: still-water level (m)"},
  bank_angle  = {32.0, Name "Site reservoir/bank_angle: mean bank slope (degrees)"},
  h           = {0.15, Name "Site reservoir/h: background element size (m)"},
  h_surface   = {0.06, Name "Site reservoir/h_surface: element size at the water level (m)"},
  band        = {0.03, Name "Site reservoir/band: half-width of the refined band (m)"},
  level_facets = {0,   Name "Site reservoir/level_facets: 1 = the still-water level on cell facets"}
];

n_sec = 4;   // cross-sections at y = 0, W/3, 2W/3, W

// Per-section shape: toe height (m) and bank-angle offset (degrees), so that
// the bank is warped across y and the bed depth differs from section to section.
z_toe()  = {0.20, 0.12, 0.16, 0.24};
d_ang()  = {-1.5, 1.0,  2.0,  -0.5};
// bed heights (m) at the fractions xi() of the way from the toe to x = L:
// a bump near the toe, a trough in the middle, a rise to the far end
xi()     = {0.15, 0.35, 0.55, 0.75, 1.0};
z_bed_0() = {0.30, 0.18, 0.05, 0.14, 0.22};
z_bed_1() = {0.26, 0.10, 0.00, 0.08, 0.18};
z_bed_2() = {0.34, 0.15, 0.03, 0.12, 0.20};
z_bed_3() = {0.38, 0.22, 0.10, 0.18, 0.26};

wires() = {};
For s In {0 : n_sec - 1}
  y = s * W / (n_sec - 1);
  a = (bank_angle + d_ang(s)) * Pi / 180;
  x_toe = (Z_top - z_toe(s)) / Tan(a);

  p_top_left = newp; Point(p_top_left) = {0, y, Z_top};
  p_toe = newp;      Point(p_toe) = {x_toe, y, z_toe(s)};
  bed_pts() = {p_toe};
  For k In {0 : #xi() - 1}
    If (s == 0)
      zb = z_bed_0(k);
    ElseIf (s == 1)
      zb = z_bed_1(k);
    ElseIf (s == 2)
      zb = z_bed_2(k);
    Else
      zb = z_bed_3(k);
    EndIf
    p = newp; Point(p) = {x_toe + xi(k) * (L - x_toe), y, zb};
    bed_pts() += {p};
  EndFor
  p_end = bed_pts(#bed_pts() - 1);
  p_top_right = newp; Point(p_top_right) = {L, y, Z_top};

  c_bank = newc; Line(c_bank) = {p_top_left, p_toe};
  c_bed  = newc; Spline(c_bed) = bed_pts();          // interpolating spline
  c_end  = newc; Line(c_end) = {p_end, p_top_right};
  c_top  = newc; Line(c_top) = {p_top_right, p_top_left};
  w = newll; Wire(w) = {c_bank, c_bed, c_end, c_top};
  wires() += {w};
EndFor

// (the statement form creates a volume; the expression form "v() = ThruSections{..}"
// in gmsh 4.8 only makes the lateral shell)
fluid = newv;
ThruSections(fluid) = { wires() };

eps = 1e-4;
big = 1e3;
vols() = {fluid};
If (level_facets)
  // split the solid by the plane z = water_level, so that the level lies on cell
  // facets (still water then stays at rest: fedem.vof.two_phase); the part of the
  // plane outside the solid is dropped
  plane = news;
  Rectangle(plane) = {-1, -1, water_level, L + 2, W + 2};
  BooleanFragments{ Volume{fluid}; Delete; }{ Surface{plane}; Delete; }
  vols() = Volume In BoundingBox{-big, -big, -big, big, big, big};
  keep() = Abs(Boundary{ Volume{vols()}; });
  all_s() = Surface In BoundingBox{-big, -big, -big, big, big, big};
  For k In {0 : #all_s() - 1}
    inside = 0;
    For j In {0 : #keep() - 1}
      If (all_s(k) == keep(j))
        inside = 1;
      EndIf
    EndFor
    If (inside == 0)
      Recursive Delete{ Surface{all_s(k)}; }
    EndIf
  EndFor
EndIf

// --- named tags ----------------------------------------------------------------
s_top()   = Surface In BoundingBox{-eps, -eps, Z_top - eps, L + eps, W + eps, Z_top + eps};
s_front() = Surface In BoundingBox{-eps, -eps, -big, L + eps, eps, big};
s_back()  = Surface In BoundingBox{-eps, W - eps, -big, L + eps, W + eps, big};
s_end()   = Surface In BoundingBox{L - eps, -eps, -big, L + eps, W + eps, big};
// the bank lies in x < L/2; every other surface reaches x = L
s_bank()  = Surface In BoundingBox{-eps, -eps, -big, L / 2, W + eps, big};
s_bed()   = Abs(CombinedBoundary{ Volume{vols()}; });
s_bed()  -= {s_top(), s_front(), s_back(), s_end(), s_bank()};

// one surface each (two each for the sides, end and bank with the level on facets)
n = 1 + (level_facets != 0);
If (#s_top() != 1 || #s_front() != n || #s_back() != n || #s_end() != n ||
    #s_bank() != n || #s_bed() != 1)
  Error("site_reservoir.geo: unexpected loft surfaces (top %g front %g back %g end %g bank %g bed %g)",
        #s_top(), #s_front(), #s_back(), #s_end(), #s_bank(), #s_bed());
EndIf

Physical Surface("top", 1)        = {s_top()};
Physical Surface("bank", 2)       = {s_bank()};
Physical Surface("bed", 3)        = {s_bed()};
Physical Surface("side_front", 4) = {s_front()};
Physical Surface("side_back", 5)  = {s_back()};
Physical Surface("far_end", 6)    = {s_end()};
Physical Volume("fluid", 1)       = {vols()};

// --- element sizes -----------------------------------------------------------
// h_surface within `band` of the still-water level, growing to h over a
// transition layer of h_surface; h everywhere else (about 55k tetrahedra).
Field[1] = Box;
Field[1].VIn  = h_surface;
Field[1].VOut = h;
Field[1].XMin = -big;
Field[1].XMax =  big;
Field[1].YMin = -big;
Field[1].YMax =  big;
Field[1].ZMin = water_level - band;
Field[1].ZMax = water_level + band;
Field[1].Thickness = h_surface;

Field[2] = MathEval;   // the background size
Field[2].F = Sprintf("%g", h);

Field[3] = Min;
Field[3].FieldsList = {1, 2};
Background Field = 3;

Mesh.MeshSizeExtendFromBoundary = 0;
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeFromCurvature = 0;
Mesh.MeshSizeMax = h;
Mesh.Algorithm = 6;     // Frontal-Delaunay surfaces
Mesh.Algorithm3D = 1;   // Delaunay volumes
Mesh.Optimize = 1;      // gmsh's tetrahedral optimiser (no Netgen in Debian gmsh)
