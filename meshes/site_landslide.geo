// The reservoir site (site_reservoir.geo) in the form of the 3-D landslide demo
// (demos/scenes/landslide_3d.toml): the bank rises to 1.8 m instead of 1.2 m and the
// still water stands at 0.7 m instead of 0.8 m, so that a heap of rock can be released
// on the bank up to a metre above the water and run down it before it meets the water.
// Everything else, the boundary tags included, is site_reservoir.geo's: a value set
// here before its DefineConstant keeps it (gmsh defines a constant only when it does
// not exist yet).
Z_top = 1.8;
water_level = 0.7;
// the level on cell facets: on cells it cuts, still water is not at rest (a still
// 0.2 s run of this site without bodies blew up at t = 0.09 s; on facets it stays
// at rest, kinetic energy 6e-7 J)
level_facets = 1;
Include "site_reservoir.geo";
