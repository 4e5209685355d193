// ImageJ's "Analyze Particles" on one image, for tests/imagej_peer.rs.
// Arguments (one string, space-separated): INPUT.png RESULTS.csv METHOD DARK(0|1)
args = split(getArgument(), " ");
open(args[0]);
if (bitDepth() == 24) run("8-bit");
if (args[3] == "1") setAutoThreshold(args[2] + " dark");
else setAutoThreshold(args[2]);
getThreshold(lower, upper);
run("Set Measurements...", "area centroid perimeter shape redirect=None decimal=6");
run("Analyze Particles...", "size=0-Infinity pixel circularity=0.00-1.00 display clear");
saveAs("Results", args[1]);
File.saveString("" + lower + " " + upper, args[1] + ".threshold");
close("*");
