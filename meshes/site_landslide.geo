// The reservoir site (site_reservoir.geo) in the form of the 3-D landslide demo
// (demos/scenes/landslide_3d.toml): 1 m wide instead of 3 m, so that the slide spans
// it as Heller & Hager's slides span their flume (their 2-D relations then apply); the
// bank rises to 1.8 m instead of 1.2 m and the still water stands at 0.7 m instead of
// 0.8 m, so that a block of rock can be released on the bank up to a metre above the
// water and run down it before it meets the water; 4 cm cells within 8 cm of the level
// (6 cm within 3 cm in site_reservoir.geo), where the wave runs (74 437 tetrahedra).
// Everything else, the boundary tags included, is site_reservoir.geo's: a value set
// here before its DefineConstant keeps it (gmsh defines a constant only when it does
// not exist yet).
W = 1.0;
Z_top = 1.8;
h_surface = 0.04;
band = 0.08;
water_level = 0.7;
// the level on cell facets: on cells it cuts, still water is not at rest (a still
// 0.2 s run of this site without bodies blew up at t = 0.09 s; on facets it stays
// at rest, kinetic energy 6e-7 J)
level_facets = 1;
Include "site_reservoir.geo";
