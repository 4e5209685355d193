// ImageJ's "Analyze Particles" on one image, for tests/imagej_peer.rs.
// Arguments (one string, space-separated): INPUT RESULTS.csv METHOD DARK(0|1) [X Y W H]
// With X Y W H the image is first cropped to that rectangle (a he4sph frame's field of view).
// A stack is analysed slice by slice, each with its own threshold: slice K's results go to
// RESULTS_sK.csv (and its threshold to RESULTS_sK.csv.threshold).
args = split(getArgument(), " ");
open(args[0]);
if (args.length > 4) {
    makeRectangle(parseInt(args[4]), parseInt(args[5]), parseInt(args[6]), parseInt(args[7]));
    run("Crop");
}
if (bitDepth() != 8) run("8-bit");
n = nSlices;
for (k = 1; k <= n; k++) {
    setSlice(k);
    out = args[1];
    if (n > 1) out = substring(out, 0, lengthOf(out) - 4) + "_s" + k + ".csv";
    if (args[3] == "1") setAutoThreshold(args[2] + " dark");
    else setAutoThreshold(args[2]);
    getThreshold(lower, upper);
    run("Set Measurements...", "area centroid perimeter shape redirect=None decimal=6");
    run("Analyze Particles...", "size=0-Infinity pixel circularity=0.00-1.00 display clear");
    saveAs("Results", out);
    File.saveString("" + lower + " " + upper, out + ".threshold");
}
close("*");
