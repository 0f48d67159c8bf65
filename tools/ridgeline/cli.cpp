// ridgeline command-line tool: argument parsing, option values, usage texts.
#include "cli.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace ridgeline::cli {

bool parsed_args::has(const char* name) const { return last(name) != nullptr; }

const std::string* parsed_args::last(const char* name) const {
  const std::string* found = nullptr;
  for (const auto& o : options)
    if (o.first == name) found = &o.second;
  return found;
}

std::vector<std::string> parsed_args::all(const char* name) const {
  std::vector<std::string> v;
  for (const auto& o : options)
    if (o.first == name) v.push_back(o.second);
  return v;
}

std::string parse_args(int argc, char** argv, int first, const std::vector<option_spec>& specs,
                       parsed_args& out) {
  bool options_done = false;
  for (int i = first; i < argc; ++i) {
    const std::string arg = argv[i];
    if (options_done || arg.size() < 2 || arg[0] != '-') {
      out.positionals.push_back(arg);
      continue;
    }
    if (arg == "--") {
      options_done = true;
      continue;
    }
    if (arg == "-h" || arg == "--help") {
      out.help = true;
      continue;
    }
    if (arg.compare(0, 2, "--") != 0) return "unknown option '" + arg + "'";
    const std::size_t eq = arg.find('=');
    const std::string name = arg.substr(2, eq == std::string::npos ? std::string::npos : eq - 2);
    const option_spec* spec = nullptr;
    for (const option_spec& s : specs)
      if (name == s.name) spec = &s;
    if (spec == nullptr) return "unknown option '--" + name + "'";
    if (!spec->takes_value) {
      if (eq != std::string::npos) return "option '--" + name + "' takes no value";
      out.options.emplace_back(name, std::string());
      continue;
    }
    if (eq != std::string::npos) {
      out.options.emplace_back(name, arg.substr(eq + 1));
    } else {
      if (i + 1 >= argc) return "option '--" + name + "' needs a value";
      out.options.emplace_back(name, argv[++i]);
    }
  }
  return {};
}

io::outcome parse_int_option(const std::string& text, const char* name, std::int64_t lo,
                             std::int64_t hi, std::int64_t& out) {
  const io::outcome err = io::outcome::failure(status::invalid_argument, std::string("--") + name +
                                                                         ": expected an integer in " + std::to_string(lo) +
                                                                         ".." + std::to_string(hi) + ", got '" + text + "'");
  if (text.empty() || text.size() > 19) return err;
  std::size_t i = text[0] == '-' ? 1 : 0;
  if (i == text.size()) return err;
  for (std::size_t k = i; k < text.size(); ++k)
    if (text[k] < '0' || text[k] > '9') return err;
  errno = 0;
  const long long v = std::strtoll(text.c_str(), nullptr, 10);
  if (errno == ERANGE || v < lo || v > hi) return err;
  out = v;
  return {};
}

io::outcome parse_double_option(const std::string& text, const char* name, double lo, double hi,
                                double& out) {
  char range[96];
  std::snprintf(range, sizeof range, "%g..%g", lo, hi);
  const io::outcome err = io::outcome::failure(
      status::invalid_argument, std::string("--") + name + ": expected a number in " + range + ", got '" + text + "'");
  if (text.empty()) return err;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v) || v < lo || v > hi)
    return err;
  out = v;
  return {};
}

namespace {

constexpr const char* main_usage =
    "usage: ridgeline <command> [options]\n"
    "\n"
    "Laser stripe extraction on PGM frames, sensor calibration, mapping to world points,\n"
    "and a simulator to try them on.\n"
    "\n"
    "commands:\n"
    "  extract    sub-pixel stripe centres of PGM frames, as CSV on stdout\n"
    "  simulate   render synthetic stripe frames (PGM) and their ground truth (CSV)\n"
    "  demo       simulate sequences in memory, extract them, print accuracy and speed\n"
    "  calibrate  calibrate camera and laser plane from lifting-platform images (JSON out)\n"
    "  map        stripe centres (the CSV of extract) to world points with a calibration\n"
    "  volume     datum plane, segmentation and region volumes of a depth map (JSON out)\n"
    "  scan       the whole chain on recorded or simulated frames: depth map and volumes\n"
    "  receive    scans from a ridgeline-head over TCP or serial: profiles, depth map, results\n"
    "  grid       3-D points of a laser grid from a calibrated stereo pair (CSV, PLY, overlay)\n"
    "  simulate-grid  render a laser-grid stereo pair with its rig and ground truth\n"
    "  stereo-calibrate  calibrate a camera pair from board image pairs (stereo calibration JSON)\n"
    "  stereo-board-pairs  render board image pairs of a random camera pair, with its truth\n"
    "  photometric  surface normals from one RGB image lit by three coloured lights (PFM, PNG)\n"
    "  fuse       laser sweep + photometric stereo: fused dense depth (PFM, PLY, PNG)\n"
    "  separate   laser-only images, backgrounds and laser centres of a sweep's colour frames\n"
    "  sweep-calibrate  a rotating laser's planes from board frames (laser planes CSV)\n"
    "  simulate-sweep-boards  render board frames of a random rotating laser, with its truth\n"
    "  simulate-sweep  render a laser sweep under three coloured lights, with planes and truth\n"
    "  help       show the help of a command: ridgeline help extract\n"
    "\n"
    "options:\n"
    "  -h, --help     this text\n"
    "  --version      the version\n"
    "\n"
    "exit status: 0 success, 1 bad input (unreadable or malformed file, frame too large,\n"
    "output error), 2 usage error (unknown command or option, bad option value).\n";

constexpr const char* extract_usage =
    "usage: ridgeline extract [options] FILE.pgm...\n"
    "\n"
    "Reads each binary PGM (P5, 8-bit, or 16-bit big-endian for maxval >= 256; the bit depth\n"
    "is the number of bits of maxval) and prints one CSV line per image line:\n"
    "  frame,row,x\n"
    "frame is the 0-based index of the file in argument order, row the row index (the column\n"
    "index with --axis cols), x the stripe centre in px with pixel centres at integer\n"
    "coordinates, exact to 1/256 px, and empty when the line has no point.\n"
    "\n"
    "options:\n"
    "  --method M       dwmf (default: DWMF-SS extractor), ggcm (grey-level centre of\n"
    "                   gravity), steger (Hessian ridge centre)\n"
    "  --axis A         rows (default: the stripe crosses every row) or cols\n"
    "  dwmf:\n"
    "  --k auto|DN      gradient threshold K: auto (default) follows each frame's measured\n"
    "                   noise and stripe contrast (K = max(3, 5 x median step / w, 24 % of\n"
    "                   the median line's largest step / w), 3 scaled by 2^(bits-8)); DN fixes\n"
    "                   K, 1..65535 (12 at 8 bits is the paper's and the library's default)\n"
    "  --filter N       mean filter width, odd, 1..15 (default 3; 1 = off)\n"
    "  --policy P       best (default), strongest, first, last, nearest or leading-edge\n"
    "                   (the candidate nearest pixel 0 of the line: extract has no calibration)\n"
    "  --centre E       how each candidate region is centred: cog (default: equation 8's\n"
    "                   centre of gravity), peak (Gaussian fit on the log intensity), robust\n"
    "                   (half-level crossing midpoint, against one-sided halos), two (a region\n"
    "                   wider than, or skewed against, the frame's single stripe fitted with\n"
    "                   two components, the brighter reported)\n"
    "  --weight W       density (default: equation 9) or linear (I - T: with --centre peak the\n"
    "                   estimator for speckle)\n"
    "  ggcm:\n"
    "  --threshold DN   weights are max(I - T, 0) (default 0, the textbook method)\n"
    "  steger:\n"
    "  --sigma PX       Gaussian scale, 0.5..5.33 px (default 2)\n"
    "  --curvature C    least ridge curvature, DN/px^2 (default 1 at 8 bits, scaled by\n"
    "                   2^(bits-8))\n"
    "\n"
    "Lines are at most 8192 px long (the width, or the height with --axis cols); images are\n"
    "at most 65535 x 65535 px and 2^28 px. Of a file holding several images only the first\n"
    "is read.\n"
    "\n"
    "Errors: each file is read and checked whole before its lines are printed. At the first\n"
    "bad file (unreadable, not P5, bad header, maxval 0, zero or absurd size, truncated data,\n"
    "frame too large) the tool prints 'ridgeline extract: FILE: reason' on stderr and exits\n"
    "with status 1; the lines of the files before it stay printed. Status 2: usage error.\n";

constexpr const char* simulate_usage =
    "usage: ridgeline simulate --scenario NAME --out DIR [options]\n"
    "       ridgeline simulate --list\n"
    "       ridgeline simulate --calib auto --out DIR [--steps N] [--step-mm Z] [--seed S]\n"
    "                          [--width W] [--height H]\n"
    "       ridgeline simulate --calib two-step --out DIR [--poses N] [--seed S] [--width W] [--height H]\n"
    "\n"
    "Renders synthetic stripe frames to DIR/frame_0000.pgm, DIR/frame_0001.pgm, ... (8-bit\n"
    "PGM; 16-bit with maxval 4095 for the 12-bit scenario bit12) and their ground truth to\n"
    "DIR/truth.csv (frame,row,x: x the true centre in px, empty where the stripe is absent),\n"
    "line for line comparable with the output of 'ridgeline extract DIR/frame_*.pgm'.\n"
    "The frame number has at least 4 digits, so that the shell's order is the frame order.\n"
    "\n"
    "options:\n"
    "  --scenario NAME  the scenario (see --list)\n"
    "  --out DIR        output directory (created when missing)\n"
    "  --frames N       number of frames, 1..100000 (default 10)\n"
    "  --width W        frame width, 1..8192 px (default 640)\n"
    "  --height H       frame height, 1..8192 px (default 480)\n"
    "  --seed S         frame n uses seed S + n (default 1)\n"
    "  --list           print the scenario names and exit\n"
    "\n"
    "--calib auto renders a lifting-platform calibration set of the default calibration scene\n"
    "(9 x 7 dots, pitch 7 mm: board dots:7x9:7) into DIR: steps.csv (step,z_mm), board_<i>.pgm\n"
    "and laser_<i>.pgm for every step i, truth.json (the true calibration, calibration file\n"
    "format, method \"truth\") and laser_truth.csv (step,u_px,v_px,X_mm,Y_mm,Z_mm: the true\n"
    "stripe centre of every image column and its world point). World points and truth.json use\n"
    "the frame calibrate recovers: the board at step 0, dot (0, 0) at the origin, X along the\n"
    "columns, Y along the rows, Z up. --steps 1..64 (default 8),\n"
    "--step-mm lift per step (default 2), --width/--height 64..8192 (default 640 x 480), step i\n"
    "uses seeds S + 2i (board) and S + 2i + 1 (laser).\n"
    "--calib two-step renders the classic method's set of the same scene: --poses N (default 15)\n"
    "free board poses, board_<k>.pgm and laser_<k>.pgm each, poses.csv, world.pgm (the board on\n"
    "the platform at Z = 0, defining the world frame), truth.json and laser_truth.csv (step = pose).\n"
    "\n"
    "exit status: 0 success, 1 output error, 2 usage error (also a scenario that cannot be\n"
    "rendered at the requested size).\n";

constexpr const char* demo_usage =
    "usage: ridgeline demo [options]\n"
    "\n"
    "Simulates frame sequences in memory (by default 50 frames of 'clean' and 20 of every\n"
    "other scenario, 640 x 480), extracts every frame with dwmf and, for comparison, with the\n"
    "baselines ggcm (textbook, T = 0), ggcm-t (T = 64 DN at 8 bits, scaled by 2^(bits-8)) and\n"
    "steger (defaults of extract), and prints per scenario and method:\n"
    "  found%    share of the rows with a stripe (truth present) where a point was reported\n"
    "  rms px    RMS error against the truth over those rows\n"
    "  outl%     share of those points more than 1 px from the truth\n"
    "  invented  measured points on rows without a stripe (dropouts; '-': none in scenario)\n"
    "  filled    gap-repair points on rows without a stripe (dwmf fills gaps <= 4 rows)\n"
    "  ms/frame, Mpx/s   median extraction time per frame (steady_clock, one thread),\n"
    "            rendering not included\n"
    "  crb px    Cramer-Rao bound on the RMS error, where the scenario has one\n"
    "\n"
    "options:\n"
    "  --frames N       frames per scenario, 1..10000 (default 50 for clean, 20 otherwise)\n"
    "  --scenario NAME  only this scenario (repeatable, or NAME,NAME,...)\n"
    "  --width W        frame width, 1..8192 px (default 640)\n"
    "  --height H       frame height, 1..8192 px (default 480)\n"
    "  --seed S         frame n of a sequence uses seed S + n (default 1)\n"
    "\n"
    "exit status: 0 success, 2 usage error.\n";

constexpr const char* calibrate_usage =
    "usage: ridgeline calibrate --board dots:ROWSxCOLS:PITCH_MM[:DIAMETER_MM] --steps DIR --out FILE.json\n"
    "                           [--method auto|two-step] [--blob FILE.bin] [--axis rows|cols|auto]\n"
    "                           [--distortion auto|none|k1|k1k2|k1k2k3|k1k2p1p2|full] [--verbose]\n"
    "                           [--frame board|profiler]\n"
    "\n"
    "--method auto (the default): the automatic lifting-platform calibration (auto_calibrate).\n"
    "DIR holds steps.csv (header step,z_mm; one line per platform step: a step number >= 0 and the\n"
    "platform Z in mm) and, for every step n, board_<n>.pgm (the dot board, light on) and\n"
    "laser_<n>.pgm (the stripe, light off). At least 3 steps.\n"
    "--method two-step: the classic method (two_step_calibrate: Zhang, then a laser-plane fit).\n"
    "DIR holds poses.csv (header pose; one pose number >= 0 a line, at least 15 poses),\n"
    "board_<n>.pgm for every pose n, laser_<n>.pgm for the poses with a stripe (at least 2), and\n"
    "world.pgm: the board lying on the platform, which defines the world frame.\n"
    "\n"
    "Every board image is detected (board_detector, dark dots on a bright board; a step or pose\n"
    "whose board is not detected is reported and left out while enough remain, world.pgm\n"
    "never), every laser image extracted with dwmf (measured points only), and the result\n"
    "written to FILE.json (format ridgeline-calibration, version 1) and, with --blob, the\n"
    "228-byte flash blob. The report (every least-squares pass, every step or pose, the\n"
    "distortion terms kept and why, every parameter with its standard deviation, warnings)\n"
    "goes to stdout and into the file. The free poses of two-step may show the board at any\n"
    "angle; the steps of auto and world.pgm must show its columns along the image's u.\n"
    "The world frame (--frame, recorded in the file as world_frame): board (the default) is the\n"
    "board at step 0 (world.pgm for two-step), dot (0, 0) at the origin, X along the columns,\n"
    "Y along the rows, Z up; profiler has X along the laser line, Y across it (away from the\n"
    "camera), Z up, Z = 0 on the same board, Y = 0 on the laser line there and X = 0 where the\n"
    "optical axis meets the laser plane (tools/README.md). The report's pose parameters stay\n"
    "the solver's (board).\n"
    "\n"
    "options:\n"
    "  --method M     auto (default) or two-step\n"
    "  --board B      dots:ROWSxCOLS:PITCH_MM[:DIAMETER_MM], e.g. dots:7x9:7 (3..64 rows and\n"
    "                 columns; dot diameter default half the pitch, 0 for point targets)\n"
    "  --steps DIR    the data set\n"
    "  --out FILE     the JSON calibration file\n"
    "  --blob FILE    also the binary blob (calib_blob.hpp) for flash\n"
    "  --distortion D the distortion terms estimated: auto (default: all five, then each term\n"
    "                 the data do not determine, |value| < 3 sigma, fixed at 0 and refitted),\n"
    "                 none, k1, k1k2, k1k2k3, k1k2p1p2 or full; the report says what was fixed\n"
    "  --verbose      progress per least-squares pass on stderr\n"
    "  --axis A       the extraction axis: rows, cols, or auto (default: both are tried on\n"
    "                 the first laser image, the one with more points is kept)\n"
    "  --frame F      the world frame of the file: board (default) or profiler\n"
    "\n"
    "exit status: 0 success, 1 bad input (missing or malformed steps.csv / poses.csv, too few\n"
    "steps or poses with a detected board, a missing or bad image, world.pgm's board not\n"
    "detected, calibration failed, no profiler frame (a laser plane parallel to the platform),\n"
    "output error), 2 usage error.\n";

constexpr const char* map_usage =
    "usage: ridgeline map --calib FILE [--axis rows|cols] [CSV]\n"
    "\n"
    "Reads the CSV that 'ridgeline extract' prints (frame,row,x) from CSV or stdin and prints\n"
    "  frame,row,x,X_mm,Y_mm,Z_mm\n"
    "the world point (map_to_world) of every stripe centre; X, Y, Z are empty where the line has\n"
    "no point or the mapping fails. The image point is (u, v) = (x, row) for --axis rows (the\n"
    "default) and (u, v) = (row, x) for --axis cols: use the axis given to extract. FILE is a\n"
    "calibration file (JSON) or a calibration blob, told apart by content.\n"
    "\n"
    "exit status: 0 success, 1 bad input (bad calibration file; a CSV with a wrong header, a\n"
    "wrong field count or a non-numeric field, reported with its line number), 2 usage error.\n";

constexpr const char* volume_usage =
    "usage: ridgeline volume --map DIR [--plane auto|roi:X0,Y0,X1,Y1|none]\n"
    "                        [--threshold-um T | --otsu 1d|3d] [--min-height-um H]\n"
    "                        [--min-area-mm2 A] [--drop-border] [--rim-cells N]\n"
    "                        [--datum-ring-cells N] [--json FILE]\n"
    "\n"
    "Reads the depth map in DIR (depth.json and the 16-bit depth.pgm it names, format\n"
    "ridgeline-depth-map version 1), fits the datum plane (PCA, robust: residuals beyond\n"
    "3 x 1.4826 MAD rejected), rewrites every height as its vertical offset above the plane\n"
    "(so eq. 16 volumes carry no tilt error), binarises, labels 8-connected regions and prints\n"
    "one line per region: id, volume mm3 (over the region dilated by --rim-cells, above the\n"
    "local datum of a --datum-ring-cells ring: the analysis of `ridgeline scan`), area mm2, max\n"
    "and mean height mm, centroid x y mm,\n"
    "bounding box mm (outer cell edges), length along the principal axis and mean width mm.\n"
    "\n"
    "options:\n"
    "  --map DIR          the depth map directory\n"
    "  --plane P          auto (default: fit over every valid cell), roi:X0,Y0,X1,Y1 (fit\n"
    "                     over the cells X0..X1, Y0..Y1, inclusive), none (heights are used\n"
    "                     as they are)\n"
    "  --threshold-um T   foreground is height > T um above the plane (default 50)\n"
    "  --otsu M           1d (Otsu on the height histogram) or 3d (the paper's 3D\n"
    "                     Otsu on height, 3x3 mean and 3x3 median)\n"
    "  --min-height-um H  drop regions whose highest cell is below H um (default 0)\n"
    "  --min-area-mm2 A   drop regions with a smaller footprint (default 0.5)\n"
    "  --drop-border      drop regions touching the map's first or last row or column\n"
    "  --rim-cells N      the volume over the region dilated by N cells (default 6; 0: the\n"
    "                     region alone)\n"
    "  --datum-ring-cells N  the ground ring outside the rim that is each region's local\n"
    "                     datum, cells (default 4; 0: the plane)\n"
    "  --json FILE        also write the report (format ridgeline-volume-report, version 1)\n"
    "\n"
    "At most 524288 foreground runs and 65536 provisional labels: more is an error (status 1),\n"
    "never a silent truncation.\n"
    "\n"
    "exit status: 0 success (also with no region), 1 bad input (missing or malformed\n"
    "depth.json or depth.pgm, sizes that disagree, plane fit failed, segmentation overflow,\n"
    "output error), 2 usage error.\n";

constexpr const char* scan_usage =
    "usage: ridgeline scan --calib FILE --frames DIR --pitch-mm P --out OUTDIR [options]\n"
    "       ridgeline scan --simulate straight|curved|annular|dots [--calib FILE] [--pitch-mm P]\n"
    "                      [--seed S] [--reflection] [--reflection-intensity R] [--write-frames]\n"
    "                      --out OUTDIR [options]\n"
    "\n"
    "Runs the whole measuring chain (measure/scan_volume.hpp) on a scan: per frame dwmf stripe\n"
    "extraction, mapping with the calibration, one depth-map row; per scan the datum plane\n"
    "(robust PCA), rectification to vertical offsets, segmentation by a height threshold and,\n"
    "per region, the eq. 16 volume over the region dilated by --rim-cells (so flanks below the\n"
    "threshold count) and the measures of `ridgeline volume`.\n"
    "\n"
    "--frames DIR: DIR holds frame_<n>.pgm, n = 0, 1, 2, ... in scan order (decimal, leading\n"
    "zeros allowed: frame_7.pgm or frame_0007.pgm, as 'ridgeline simulate' writes), one frame\n"
    "per P mm of travel. Every number from 0 to the highest must be there exactly once: a gap\n"
    "or a frame named twice is an error (status 1). Other files are ignored. All frames must\n"
    "have the calibration's image size and the same maxval.\n"
    "--simulate PART: renders the scan of a ready-made part of the scan simulator (default\n"
    "scene, 640 x 480, 8-bit) in memory; the calibration defaults to the simulator's exact one.\n"
    "The report then also has each region's true volume (nearest feature within 3 mm).\n"
    "\n"
    "options:\n"
    "  --calib FILE        calibration file (JSON) or blob; required with --frames\n"
    "  --frames DIR        recorded frames (see above)\n"
    "  --simulate PART     straight, curved, annular or dots\n"
    "  --pitch-mm P        travel per frame, whole um, 0.001..100 (required with --frames;\n"
    "                      default 0.1 with --simulate)\n"
    "  --seed S            simulator noise seed (default 1)\n"
    "  --reflection        simulate the transparent bead's secondary reflection (default off)\n"
    "  --reflection-intensity R  its peak over the stripe's on the substrate, 0..1 (default\n"
    "                      0.35; implies --reflection)\n"
    "  --write-frames      also write the rendered frames to OUTDIR/frames/frame_<nnnn>.pgm and\n"
    "                      the calibration used to OUTDIR/frames/calibration.json\n"
    "  --cell-um D         map cell size across the scan, um (default 100); along the scan\n"
    "                      one row per frame (the pitch)\n"
    "  --axis A            stripe axis: rows, cols or auto (default: both tried on frame 0,\n"
    "                      the one with more points kept)\n"
    "  --threshold-um T    foreground: height above the datum > T um (default 50)\n"
    "  --min-area-mm2 A    drop regions with a smaller footprint (default 0.5)\n"
    "  --rim-cells N       rim margin of the volume, cells (default 6; 0: the region only)\n"
    "  --datum-ring-cells N  ring beyond the rim whose ground (|height| <= --threshold-um) is\n"
    "                      the region's local datum, cells (default 4; 0: the fitted plane)\n"
    "  --material M        opaque (default) or transparent: for transparent parts (adhesive\n"
    "                      beads and dots, whose substrate shows through them as a second\n"
    "                      stripe on the ground line) --policy defaults to leading-edge and\n"
    "                      --reflection-side to auto\n"
    "  --policy P          peak selection per line: best (DWMF-SS, default for opaque),\n"
    "                      strongest, first, last, nearest (to the last line's point) or\n"
    "                      leading-edge (the surface nearest the sensor, from the calibration)\n"
    "  --reflection-side S none, after, before or auto (default none; auto with --material\n"
    "                      transparent): correct each frame for a transparent part's\n"
    "                      reflection from the substrate, which lies on the substrate's stripe\n"
    "                      at larger (after) or smaller (before) positions along the line than\n"
    "                      the part's stripe; auto: the side from the calibration's geometry\n"
    "                      (extract/reflection.hpp)\n"
    "  --centre E          cog (default), peak, two or robust: how each stripe region is\n"
    "                      centred (as ridgeline extract --centre)\n"
    "  --weight W          density (default) or linear: the pixel weights (as extract)\n"
    "  --k auto|DN         extraction's gradient threshold K, as in 'ridgeline extract'\n"
    "                      (default auto)\n"
    "  --max-gap-um G      interpolate a profile across X gaps up to G um (default 1500:\n"
    "                      occluded flanks)\n"
    "  --out OUTDIR        output directory (created when missing)\n"
    "  --preview-range-mm LO,HI  the heights at the ends of preview.png's colour bar (default:\n"
    "                      the 0.5 % and 99.5 % quantiles of the map's heights)\n"
    "\n"
    "Writes OUTDIR/depth.pgm + depth.json (the depth map, heights above the fitted datum\n"
    "plane; 'ridgeline volume --map OUTDIR --plane none' reads it), preview.png (the heights\n"
    "above the datum, the regions outlined with their volumes, a colour bar and a scale in mm),\n"
    "points.ply,\n"
    "points.csv and report.json (format ridgeline-scan-report, version 1), and prints a table.\n"
    "\n"
    "exit status: 0 success (also with no region), 1 bad input (bad calibration file, missing\n"
    "or corrupt frames, a gap in the numbering, a size or maxval change, plane fit failed,\n"
    "segmentation overflow, output error), 2 usage error.\n";

constexpr const char* receive_usage =
    "usage: ridgeline receive --tcp HOST:PORT --out DIR [options]\n"
    "       ridgeline receive --serial DEVICE [--baud N] --out DIR [options]\n"
    "\n"
    "Connects to a ridgeline-head, sends the commands given (in order, each answered before the\n"
    "next), then waits for the next complete scan (a partial scan in progress when it connects is\n"
    "skipped), shows progress on stderr, and writes DIR/scan_<k>/: profiles.csv, profiles.bin,\n"
    "depth.pgm + depth.json (the map rebuilt from the profiles, before levelling), preview.png\n"
    "(that map levelled and segmented as the head does with the scan defaults: heights above\n"
    "the datum, the regions outlined with their volumes, a colour bar and a scale in mm) and\n"
    "results.json (the head's measurement and the receiver's counters). Prints the measured\n"
    "volume beside the true one when the head runs the simulator.\n"
    "\n"
    "options:\n"
    "  --scans N           complete scans to save (default 1; 0: only send the commands)\n"
    "  --timeout-s T       give up after T s without them (default 60; exit status 1)\n"
    "  --command C         start | stop | read-version (repeatable)\n"
    "  --set-exposure-us N set_exposure\n"
    "  --set-period-us N   set_trigger_mode free-run with period N (refused while running)\n"
    "  --quiet             no progress line\n"
    "  --preview-range-mm LO,HI  the heights at the ends of preview.png's colour bar (default:\n"
    "                      the 0.5 % and 99.5 % quantiles of the map's heights)\n"
    "  --no-preview        no preview.png (its analysis and drawing take time per scan in which\n"
    "                      the link is not read: for long runs at high rates)\n"
    "\n"
    "exit status: 0 success, 1 connection failure, timeout or output error, 2 usage error (or\n"
    "not available: a build without port/linux).\n";

constexpr const char* help_usage =
    "usage: ridgeline help [COMMAND]\n"
    "\n"
    "Shows the help of COMMAND (extract, simulate, demo, calibrate, map, volume, scan, receive,\n"
    "grid, simulate-grid, stereo-calibrate, stereo-board-pairs, photometric, separate, fuse,\n"
    "sweep-calibrate, simulate-sweep-boards, simulate-sweep), or the overview.\n";

}  // namespace

const char* usage_text(const std::string& command) {
  if (command.empty()) return main_usage;
  if (command == "extract") return extract_usage;
  if (command == "simulate") return simulate_usage;
  if (command == "demo") return demo_usage;
  if (command == "calibrate") return calibrate_usage;
  if (command == "map") return map_usage;
  if (command == "volume") return volume_usage;
  if (command == "scan") return scan_usage;
  if (command == "receive") return receive_usage;
  if (command == "help") return help_usage;
  if (const char* text = fuse_usage_text(command)) return text;
  if (const char* text = grid_usage_text(command)) return text;
  if (const char* text = photometric_usage_text(command)) return text;
  if (const char* text = separate_usage_text(command)) return text;
  if (const char* text = sweep_calib_usage_text(command)) return text;
  if (const char* text = sweep_sim_usage_text(command)) return text;
  return stereo_usage_text(command);
}

io::outcome parse_int_options(const parsed_args& a, const std::vector<int_option>& table) {
  for (const int_option& o : table)
    if (const std::string* v = a.last(o.name)) {
      io::outcome r = parse_int_option(*v, o.name, o.lo, o.hi, *o.value);
      if (!r.ok()) return r;
    }
  return {};
}

int input_error(const char* command, const std::string& path, const std::string& reason) {
  std::fflush(stdout);
  std::fprintf(stderr, "ridgeline %s: %s: %s\n", command, path.c_str(), reason.c_str());
  return exit_bad_input;
}

int bad_input(const char* command, const std::string& message) {
  std::fflush(stdout);
  std::fprintf(stderr, "ridgeline %s: %s\n", command, message.c_str());
  return exit_bad_input;
}

int parse_command_args(int argc, char** argv, const char* command, const std::vector<option_spec>& specs,
                       parsed_args& out, bool positionals) {
  const std::string err = parse_args(argc, argv, 2, specs, out);
  if (!err.empty()) return usage_error(command, err);
  if (out.help) {
    std::fputs(usage_text(command), stdout);
    return exit_ok;
  }
  if (!positionals && !out.positionals.empty())
    return usage_error(command, "unexpected argument '" + out.positionals[0] + "'");
  return -1;
}

int usage_error(const char* command, const std::string& message) {
  std::fflush(stdout);
  if (command != nullptr && *command != '\0') {
    std::fprintf(stderr, "ridgeline %s: %s\n", command, message.c_str());
    // The synopsis: the usage text up to its first blank line.
    if (const char* u = usage_text(command)) {
      const char* end = std::strstr(u, "\n\n");
      std::fprintf(stderr, "%.*s\n", static_cast<int>(end ? end - u : std::strlen(u)), u);
    }
    std::fprintf(stderr, "Try 'ridgeline help %s'.\n", command);
  } else {
    std::fprintf(stderr, "ridgeline: %s\n\n%s", message.c_str(), main_usage);
  }
  return exit_usage;
}

}  // namespace ridgeline::cli
