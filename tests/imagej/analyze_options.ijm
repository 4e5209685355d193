// ImageJ's "Analyze Particles" with a fixed threshold, a size range and a circularity range, for
// tests/imagej_peer.rs (`count --threshold N --min-area --max-area --circularity`).
// Arguments (one string, space-separated): INPUT RESULTS.csv LOWER UPPER MIN MAX CMIN CMAX
// The pixels in [LOWER, UPPER] are the objects; MAX may be "Infinity".
args = split(getArgument(), " ");
open(args[0]);
if (bitDepth() != 8) run("8-bit");
setThreshold(parseInt(args[2]), parseInt(args[3]));
run("Set Measurements...", "area centroid perimeter shape redirect=None decimal=6");
run("Analyze Particles...", "size=" + args[4] + "-" + args[5] + " pixel circularity=" + args[6] + "-" + args[7] + " display clear");
saveAs("Results", args[1]);
close("*");
