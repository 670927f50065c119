#!/usr/bin/env python3
"""The bad-input catalogue: what a user can get wrong, one row per case.

Each row: a setup (a fixture from `firebot make-tiny`, then edited), the
command, the documented exit code (README: 1 bad input or config, 64 usage,
never 2 = internal error, never a signal) and a fragment of the message,
which must name the file or parameter and the problem. After a failing run
the output must not pretend to be complete: a JSON written there says
`completed: false` (or has a `status` that is not ok), or nothing is written.

  bad_inputs.py FIREBOT [MAKE_TEST_BAGS]         run every case (CTest)
  bad_inputs.py FIREBOT --markdown > README.md   the table as Markdown
  bad_inputs.py FIREBOT -k WORD                  only cases whose name has WORD

Standard library only (no numpy): PNGs are written with zlib.
"""
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import zlib


def png_bytes(width, height, bit_depth=8, color_type=0, value=100):
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)
    channels = 3 if color_type == 2 else 1
    sample = struct.pack(">H", value) if bit_depth == 16 else bytes([value & 255])
    row = b"\x00" + sample * (width * channels)
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(row * height)) +
            chunk(b"IEND", b""))


class Ctx:
    """Paths of one case: `d` its own folder, `seq` its fixture copy."""

    def __init__(self, root, fixtures, name):
        self.d = os.path.join(root, re.sub(r"[^A-Za-z0-9]+", "_", name))
        os.makedirs(self.d)
        self.fixtures = fixtures
        self.seq = os.path.join(self.d, "seq")

    def tiny(self, kind="tiny16"):
        shutil.copytree(self.fixtures[kind], self.seq, symlinks=True)
        return self.seq

    def p(self, *parts):
        return os.path.join(self.d, *parts)

    def s(self, *parts):
        return os.path.join(self.seq, *parts)

    def write(self, path, data):
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
        return path

    def read(self, path):
        with open(path, "rb") as f:
            return f.read()

    def lines(self, path):
        return self.read(path).decode().splitlines(keepends=True)

    def first_png(self, cam="cam0", index=0):
        folder = self.s("mav0", cam, "data")
        return os.path.join(folder, sorted(os.listdir(folder))[index])

    def edit_yaml(self, path, key, value):
        text = self.read(path).decode()
        new, n = re.subn(r"(?m)^%s:.*$" % re.escape(key), "%s: %s" % (key, value), text)
        assert n == 1, (path, key)
        self.write(path, new)

    def edit_T_BS(self, path, data):
        text = self.read(path).decode()
        new, n = re.subn(r"(?s)(T_BS:.*?data: *)\[[^\]]*\]", lambda m: m.group(1) + data, text, count=1)
        assert n == 1, path
        self.write(path, new)


CASES = []


def case(name, exit_code, fragment, out=None):
    """Registers a case: the decorated function sets up and returns argv
    (without the firebot binary; "$BAGS" as argv[0] runs make_test_bags)."""
    def register(setup):
        CASES.append({"name": name, "exit": exit_code, "fragment": fragment, "setup": setup, "out": out})
        return setup
    return register


AGC = ["agc", "--no-images", "--quiet"]


def agc(c, seq=None):
    return AGC + ["--dataset", seq or c.seq, "--out", c.p("out")]


# ---- the sequence folder and data.csv -----------------------------------------
@case("sequence folder missing", 1, "no_such_seq: sequence folder not found", out="out")
def _(c):
    return agc(c, c.p("no_such_seq"))


@case("cam1 folder missing", 1, "mav0/cam1: camera folder not found", out="out")
def _(c):
    c.tiny(); shutil.rmtree(c.s("mav0", "cam1"))
    return agc(c)


@case("cam0 data.csv missing", 1, "cam0/data.csv: file not found", out="out")
def _(c):
    c.tiny(); os.remove(c.s("mav0", "cam0", "data.csv"))
    return agc(c)


@case("data.csv empty (0 bytes): a dataset with 0 pairs", 1, "no stereo pairs", out="out")
def _(c):
    c.tiny(); c.write(c.s("mav0", "cam0", "data.csv"), "")
    return agc(c)


@case("data.csv with the header only: 0 pairs", 1, "no stereo pairs", out="out")
def _(c):
    c.tiny(); path = c.s("mav0", "cam0", "data.csv"); c.write(path, c.lines(path)[0])
    return agc(c)


@case("no left/right timestamps in common: 0 pairs", 1, "no stereo pairs", out="out")
def _(c):
    c.tiny(); path = c.s("mav0", "cam1", "data.csv"); lines = c.lines(path)
    shifted = [lines[0]] + ["%d,%s" % (int(l.split(",")[0]) + 20_000_000, l.split(",", 1)[1]) for l in lines[1:]]
    c.write(path, "".join(shifted))
    return agc(c)


@case("data.csv with a wrong column count", 1, "cam0/data.csv:2:", out="out")
def _(c):
    c.tiny(); path = c.s("mav0", "cam0", "data.csv"); lines = c.lines(path)
    lines[1] = lines[1].rstrip("\n") + ",extra\n"
    c.write(path, "".join(lines))
    return agc(c)


@case("data.csv with a trailing comma", 1, "cam0/data.csv:2:", out="out")
def _(c):
    c.tiny(); path = c.s("mav0", "cam0", "data.csv"); lines = c.lines(path)
    lines[1] = lines[1].rstrip("\n") + ",\n"
    c.write(path, "".join(lines))
    return agc(c)


@case("data.csv with a non-numeric timestamp", 1, "cam0/data.csv:3:", out="out")
def _(c):
    c.tiny(); path = c.s("mav0", "cam0", "data.csv"); lines = c.lines(path)
    lines[2] = "12x34," + lines[2].split(",", 1)[1]
    c.write(path, "".join(lines))
    return agc(c)


@case("data.csv with unsorted timestamps", 1, "cam0/data.csv:3:", out="out")
def _(c):
    c.tiny(); path = c.s("mav0", "cam0", "data.csv"); lines = c.lines(path)
    lines[1], lines[2] = lines[2], lines[1]
    c.write(path, "".join(lines))
    return agc(c)


@case("data.csv with a duplicated timestamp", 1, "cam1/data.csv:3:", out="out")
def _(c):
    c.tiny(); path = c.s("mav0", "cam1", "data.csv"); lines = c.lines(path)
    lines.insert(2, lines[1])
    c.write(path, "".join(lines))
    return agc(c)


@case("data.csv with a UTF-8 BOM and CRLF line ends reads (Excel's export)", 0, "")
def _(c):
    c.tiny(); path = c.s("mav0", "cam0", "data.csv")
    c.write(path, b"\xef\xbb\xbf" + c.read(path).replace(b"\n", b"\r\n"))
    return agc(c)


@case("a dataset of one frame runs", 0, "")
def _(c):
    c.tiny("tiny1")
    return agc(c)


@case("a symlink loop as the sequence folder", 1, "loop", out="out")
def _(c):
    os.symlink(c.p("loop"), c.p("loop"))
    return agc(c, c.p("loop"))


# ---- PNGs -------------------------------------------------------------------
@case("PNG listed in data.csv missing", 1, ".png: file not found", out="out")
def _(c):
    c.tiny(); os.remove(c.first_png("cam1"))
    return agc(c)


@case("PNG empty (0 bytes)", 1, ".png: ", out="out")
def _(c):
    c.tiny(); c.write(c.first_png(), b"")
    return agc(c)


@case("PNG corrupt (text)", 1, ".png: ", out="out")
def _(c):
    c.tiny(); c.write(c.first_png(), "this is not a PNG\n" * 10)
    return agc(c)


@case("PNG truncated to half", 1, ".png: ", out="out")
def _(c):
    c.tiny(); path = c.first_png(); data = c.read(path); c.write(path, data[: len(data) // 2])
    return agc(c)


@case("PNG of 20 MB junk", 1, ".png: ", out="out")
def _(c):
    c.tiny(); c.write(c.first_png(), os.urandom(20 * 1024 * 1024))
    return agc(c)


@case("PNG with a huge size in its header (30000x30000)", 1, "more than 16384 a side", out="out")
def _(c):
    c.tiny(); data = bytearray(png_bytes(4, 4, 16)); data[16:24] = struct.pack(">II", 30000, 30000)
    c.write(c.first_png(), bytes(data))
    return agc(c)


@case("PNG is a folder", 1, "is not a regular file", out="out")
def _(c):
    c.tiny(); path = c.first_png(); os.remove(path); os.makedirs(path)
    return agc(c)


@case("PNG is a symlink loop", 1, ".png", out="out")
def _(c):
    c.tiny(); path = c.first_png(); os.remove(path); os.symlink(path, path)
    return agc(c)


@case("PNG in colour (RGB with different channels)", 1, "expected single-channel 8- or 16-bit", out="out")
def _(c):
    c.tiny()
    rgb = bytearray(png_bytes(160, 128, 8, 2, value=0))
    # Make the channels differ: R = 0 and G = B = 0 would pass as gray, so rebuild with a coloured row.
    row = b"\x00" + bytes([10, 200, 30]) * 160
    ihdr = struct.pack(">IIBBBBB", 160, 128, 8, 2, 0, 0, 0)
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)
    c.write(c.first_png(), b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(row * 128)) + chunk(b"IEND", b""))
    return agc(c)


@case("16-bit left with 8-bit right", 1, "bit", out="out")
def _(c):
    c.tiny(); c.write(c.first_png("cam1"), png_bytes(160, 128, 8, value=120))
    return agc(c)


@case("left and right of different sizes", 1, "size", out="out")
def _(c):
    c.tiny(); c.write(c.first_png("cam1"), png_bytes(80, 64, 16, value=9000))
    return agc(c)


@case("images of another size than the calibration", 1, "does not match the calibration size", out="out")
def _(c):
    c.tiny(); c.edit_yaml(c.s("mav0", "cam0", "sensor.yaml"), "resolution", "[320, 256]")
    c.edit_yaml(c.s("mav0", "cam1", "sensor.yaml"), "resolution", "[320, 256]")
    return agc(c)


# ---- calibration ------------------------------------------------------------
def calib(c):
    return ["calib", "--dataset", c.seq, "--out", c.p("rect.yaml")]


def calib_cam_imu(c):
    return ["calib", "cam-imu", "--dataset", c.seq, "--out", c.p("camimu"), "--quiet"]


@case("calib cam-imu on a sequence without IMU samples", 1, "imu0/data.csv: no IMU samples", out="camimu")
def _(c):
    c.tiny(); os.remove(c.s("mav0", "imu0", "data.csv"))
    return calib_cam_imu(c)


@case("calib cam-imu on a sequence too short to calibrate", 1, "too few frames", out="camimu")
def _(c):
    c.tiny()
    return calib_cam_imu(c)


@case("focal length NaN", 1, "cam0/sensor.yaml", out="rect.yaml")
def _(c):
    c.tiny(); c.edit_yaml(c.s("mav0", "cam0", "sensor.yaml"), "intrinsics", "[.nan, 100.0, 80.0, 64.0]")
    return calib(c)


@case("focal length Inf", 1, "cam0/sensor.yaml", out="rect.yaml")
def _(c):
    c.tiny(); c.edit_yaml(c.s("mav0", "cam0", "sensor.yaml"), "intrinsics", "[.inf, 100.0, 80.0, 64.0]")
    return calib(c)


@case("focal length zero", 1, "cam1/sensor.yaml", out="rect.yaml")
def _(c):
    c.tiny(); c.edit_yaml(c.s("mav0", "cam1", "sensor.yaml"), "intrinsics", "[0.0, 100.0, 80.0, 64.0]")
    return calib(c)


@case("T_BS whose rotation is not a rotation", 1, "cam1/sensor.yaml", out="rect.yaml")
def _(c):
    c.tiny()
    c.edit_T_BS(c.s("mav0", "cam1", "sensor.yaml"), "[2.0, 0.0, 0.0, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]")
    return calib(c)


@case("T_BS with 15 values", 1, "T_BS", out="rect.yaml")
def _(c):
    c.tiny()
    c.edit_T_BS(c.s("mav0", "cam0", "sensor.yaml"), "[1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]")
    return calib(c)


@case("distortion with 3 coefficients", 1, "cam0/sensor.yaml", out="rect.yaml")
def _(c):
    c.tiny(); c.edit_yaml(c.s("mav0", "cam0", "sensor.yaml"), "distortion_coefficients", "[0.0, 0.0, 0.0]")
    return calib(c)


@case("sensor.yaml that is not YAML", 1, "cam0/sensor.yaml", out="rect.yaml")
def _(c):
    c.tiny(); c.write(c.s("mav0", "cam0", "sensor.yaml"), "{{{ [[[ : : :\n\x01\x02")
    return calib(c)


@case("OpenCV stereo file missing", 1, "no_such.yaml", out="rect.yaml")
def _(c):
    return ["calib", "--opencv", c.p("no_such.yaml"), "--out", c.p("rect.yaml")]


@case("OpenCV stereo file with a non-rotation R", 1, "stereo.yaml", out="rect.yaml")
def _(c):
    K = "[100., 0., 80., 0., 100., 64., 0., 0., 1.]"
    def m(name, r, cols, data):
        return "%s: !!opencv-matrix\n   rows: %d\n   cols: %d\n   dt: d\n   data: %s\n" % (name, r, cols, data)
    c.write(c.p("stereo.yaml"), "%YAML:1.0\n---\nimage_width: 160\nimage_height: 128\n" + m("K1", 3, 3, K) +
            m("D1", 1, 4, "[0., 0., 0., 0.]") + m("K2", 3, 3, K) + m("D2", 1, 4, "[0., 0., 0., 0.]") +
            m("R", 3, 3, "[1., 1., 0., 0., 1., 0., 0., 0., 1.]") + m("T", 3, 1, "[-0.1, 0., 0.]"))
    return ["calib", "--opencv", c.p("stereo.yaml"), "--out", c.p("rect.yaml")]


@case("OpenCV stereo XML with a damaged declaration (crashed OpenCV 4.6)", 1, "stereo.xml: malformed XML declaration", out="rect.yaml")
def _(c):
    c.write(c.p("stereo.xml"), "<?xmli veK1rsion=\n")
    return ["calib", "--opencv", c.p("stereo.xml"), "--out", c.p("rect.yaml")]


@case("calibration output under a regular file", 1, "/etc/passwd/x", out=None)
def _(c):
    c.tiny()
    return ["calib", "--dataset", c.seq, "--out", "/etc/passwd/x/rect.yaml"]


def calib_stereo(c, *extra):
    return ["calib", "stereo", "--dataset", c.seq, "--out", c.p("cal"), "--quiet"] + list(extra)


@case("calib stereo: a recording in which no board is seen", 1, "circle grid was found in none of", out="cal")
def _(c):
    c.tiny()
    return calib_stereo(c)


@case("calib stereo: not an ASL recording", 1, "no mav0/ folder", out="cal")
def _(c):
    os.makedirs(c.p("empty"), exist_ok=True)
    return ["calib", "stereo", "--dataset", c.p("empty"), "--out", c.p("cal"), "--quiet"]


@case("calib stereo: an unknown lens model", 64, "--distortion", out="cal")
def _(c):
    c.tiny()
    return calib_stereo(c, "--distortion", "k7")


@case("calib stereo: a reference calibration that does not exist", 1, "missing.yaml", out="cal")
def _(c):
    c.tiny()
    return calib_stereo(c, "--compare", c.p("missing.yaml"))


# ---- IMU and ground truth -----------------------------------------------------
def import_images(c, *extra):
    return ["import", "images", "--left", c.s("mav0", "cam0", "data"), "--right", c.s("mav0", "cam1", "data"),
            "--calib", c.s("mav0", "cam0", "sensor.yaml"), "--calib", c.s("mav0", "cam1", "sensor.yaml"),
            "--out", c.p("imported"), "--quiet"] + list(extra)


@case("IMU rate 0 in imu0/sensor.yaml", 1, "imu0/sensor.yaml", out="imported")
def _(c):
    c.tiny(); c.edit_yaml(c.s("mav0", "imu0", "sensor.yaml"), "rate_hz", "0.0")
    return import_images(c, "--imu", c.s("mav0", "imu0", "data.csv"), "--imu-calib", c.s("mav0", "imu0", "sensor.yaml"))


@case("IMU csv with a wrong column count", 1, "imu0/data.csv", out="imported")
def _(c):
    c.tiny(); path = c.s("mav0", "imu0", "data.csv"); lines = c.lines(path)
    lines = [lines[0]] + [",".join(l.rstrip("\n").split(",")[:5]) + "\n" for l in lines[1:]]
    c.write(path, "".join(lines))
    return import_images(c, "--imu", path, "--imu-calib", c.s("mav0", "imu0", "sensor.yaml"))


@case("ground truth with NaN", 1, "groundtruth", out="out")
def _(c):
    c.tiny(); path = c.s("groundtruth.tum"); lines = c.lines(path)
    i = next(i for i, l in enumerate(lines) if not l.startswith("#"))
    f = lines[i].split(); f[1] = "nan"; lines[i] = " ".join(f) + "\n"
    c.write(path, "".join(lines))
    return agc(c)


@case("ASL ground truth with unsorted timestamps", 1, "state_groundtruth_estimate0/data.csv", out="out")
def _(c):
    c.tiny(); path = c.s("mav0", "state_groundtruth_estimate0", "data.csv"); lines = c.lines(path)
    i = next(i for i, l in enumerate(lines) if not l.startswith("#"))
    lines[i], lines[i + 1] = lines[i + 1], lines[i]
    c.write(path, "".join(lines))
    return agc(c)


@case("eval: estimate file missing", 1, "no_such.tum", out=None)
def _(c):
    c.tiny()
    return ["eval", c.p("no_such.tum"), c.s("groundtruth.tum"), "--no-plot", "--quiet"]


@case("eval: estimate with a wrong column count", 1, "est.tum", out=None)
def _(c):
    c.tiny(); c.write(c.p("est.tum"), "1.0 0 0 0 0 0 1\n")
    return ["eval", c.p("est.tum"), c.s("groundtruth.tum"), "--no-plot", "--quiet"]


# ---- configs ------------------------------------------------------------------
def bench(c, config_text, name="config.json"):
    c.tiny("tiny16")
    c.write(c.p(name), config_text)
    return ["bench", "--dataset", c.seq, "--config", c.p(name), "--frames", "2", "--out", c.p("run.json"), "--quiet"]


ORB = '{"name": "X", "extractor": {"type": "orb"%s}, "descriptor": {"type": "orb"}, "matcher": {"type": "bruteforce"}}'


@case("bench config: unknown plugin", 1, "unknown extractor 'orbb'", out="run.json")
def _(c):
    return bench(c, '{"pipelines": [%s]}' % ORB.replace('"orb"', '"orbb"', 1) % "")


@case("bench config: unknown parameter", 1, "nfeaturez", out="run.json")
def _(c):
    return bench(c, '{"pipelines": [%s]}' % (ORB % ', "params": {"nfeaturez": 100}'))


@case("bench config: parameter out of range", 1, "nfeatures", out="run.json")
def _(c):
    return bench(c, '{"pipelines": [%s]}' % (ORB % ', "params": {"nfeatures": -5}'))


@case("bench config: parameter of the wrong JSON type", 1, "nfeatures", out="run.json")
def _(c):
    return bench(c, '{"pipelines": [%s]}' % (ORB % ', "params": {"nfeatures": "many"}'))


@case("bench config: pipelines is not an array", 1, "config.json", out="run.json")
def _(c):
    return bench(c, '{"pipelines": {"name": "X"}}')


@case("bench config that is not JSON", 1, "config.json: malformed JSON", out="run.json")
def _(c):
    return bench(c, "pipelines: [orb]\n")


@case("bench config missing", 1, "no_such.json", out="run.json")
def _(c):
    c.tiny()
    return ["bench", "--dataset", c.seq, "--config", c.p("no_such.json"), "--out", c.p("run.json"), "--quiet"]


@case("thermal config with an unknown key", 1, "thermal.json", out="out")
def _(c):
    c.tiny(); c.write(c.p("thermal.json"), '{"agc": {"no_such_key": 1}}')
    return agc(c) + ["--config", c.p("thermal.json")]


@case("slam config that is not JSON", 1, "slam.json", out="slamout")
def _(c):
    c.tiny(); c.write(c.p("slam.json"), "[1, 2,")
    return ["slam", "--dataset", c.seq, "--config", c.p("slam.json"), "--out", c.p("slamout"), "--quiet"]


@case("bench baseline that is not a run file", 1, "baseline", out=None)
def _(c):
    args = bench(c, '{"pipelines": [%s]}' % (ORB % ""))
    c.write(c.p("baseline.json"), '{"schema": "firebot.bench/1", "results": [{"dataset": 3}]}')
    return args + ["--baseline", c.p("baseline.json")]


# ---- outputs ------------------------------------------------------------------
@case("agc output folder under a regular file", 1, "/etc/passwd/x", out=None)
def _(c):
    c.tiny()
    return AGC + ["--dataset", c.seq, "--out", "/etc/passwd/x"]


@case("bench run file under a regular file", 1, "/etc/passwd/x", out=None)
def _(c):
    c.tiny()
    return ["bench", "--dataset", c.seq, "--pipelines", "ORB", "--frames", "2", "--out", "/etc/passwd/x/run.json", "--quiet"]


@case("bench run file on a full disk (/dev/full)", 1, "/dev/full", out=None)
def _(c):
    c.tiny()
    return ["bench", "--dataset", c.seq, "--pipelines", "ORB", "--frames", "2", "--out", "/dev/full", "--quiet"]


# ---- report -------------------------------------------------------------------
@case("report: run file that is not JSON", 1, "run.json", out="report")
def _(c):
    c.write(c.p("run.json"), "{not json")
    return ["report", c.p("run.json"), "--out", c.p("report")]


@case("report: run file missing a field", 1, "run.json", out="report")
def _(c):
    c.write(c.p("run.json"), '{"schema": "firebot.bench/1", "completed": true, "results": [{"dataset": "tiny"}]}')
    return ["report", c.p("run.json"), "--out", c.p("report")]


# ---- sweeps: shards, merge, sweep files, SLAM run lists ----------------------
@case("merge: a shard truncated mid-write", 1, "shard-0-of-2.json", out="run.json")
def _(c):
    c.write(c.p("shard-0-of-2.json"), '{"schema": "firebot.bench/1", "shard": {"index": 0, "count"')
    return ["merge", c.p("shard-0-of-2.json"), "--out", c.p("run.json")]


@case("merge: a shard with a results list of the wrong type", 1, "shard.json", out="run.json")
def _(c):
    c.write(c.p("shard.json"), json.dumps({
        "schema": "firebot.bench/1", "completed": True, "environment": {}, "protocol": {},
        "datasets": [{"name": "a", "pairs_selected": 2}], "results": "all",
        "shard": {"index": 0, "count": 1, "block_pairs": 16, "pipelines": ["ORB"], "pipeline_costs_ms": [1.0],
                  "items": [{"dataset": 0, "pipeline": 0, "begin": 0, "end": 2}]}}))
    return ["merge", c.p("shard.json"), "--out", c.p("run.json")]


@case("merge: a plain run file is not a shard", 1, "not a shard", out="merged.json")
def _(c):
    c.tiny()
    subprocess.run([c.fixtures["firebot"], "bench", "--dataset", c.seq, "--pipelines", "ORB", "--frames", "2",
                    "--quiet", "--out", c.p("run.json")], check=True, capture_output=True)
    return ["merge", c.p("run.json"), "--out", c.p("merged.json")]


@case("sweep file: a key of the wrong type", 1, "sweep.json: bench: parameter 'shards'", out="sweep")
def _(c):
    c.write(c.p("sweep.json"), '{"schema": "firebot.sweep/1", "simulate": {"presets": ["tiny"]}, "bench": {"shards": "4"}}')
    return ["sweep", c.p("sweep.json"), "--out", c.p("sweep")]


@case("sweep file: a config that is not there", 1, "nope.json", out="sweep")
def _(c):
    c.write(c.p("sweep.json"), '{"schema": "firebot.sweep/1", "simulate": {"presets": ["tiny"]}, "bench": {"configs": ["nope.json"]}}')
    return ["sweep", c.p("sweep.json"), "--out", c.p("sweep")]


@case("slam run list: a run without a dataset", 1, "runs[0]: \"dataset\" is required", out="slam")
def _(c):
    c.write(c.p("runs.json"), '{"schema": "firebot.slam-runs/1", "runs": [{"seed": 1}]}')
    return ["slam", "--runs", c.p("runs.json"), "--out", c.p("slam")]


@case("slam run list: two runs of one name", 1, "a second run named", out="slam")
def _(c):
    c.tiny()
    c.write(c.p("runs.json"), json.dumps({"schema": "firebot.slam-runs/1",
                                          "runs": [{"dataset": c.seq, "name": "a"}, {"dataset": c.seq, "name": "a"}]}))
    return ["slam", "--runs", c.p("runs.json"), "--out", c.p("slam")]


# ---- operator view ----------------------------------------------------------------
@case("view: a folder that is not a SLAM output", 1, "neither map.ply nor trajectory.tum")
def _(c):
    c.write(c.p("run", "notes.txt"), "not an output")
    return ["view", c.p("run"), "--seconds", "0"]


@case("view: --bind without a port number", 1, "--bind '127.0.0.1:http'")
def _(c):
    c.write(c.p("run", "trajectory.tum"), "1.0 0 0 0 0 0 0 1\n")
    return ["view", c.p("run"), "--bind", "127.0.0.1:http", "--seconds", "0"]


@case("view: an address this machine does not have", 1, "cannot bind to 203.0.113.7:8080")
def _(c):
    c.write(c.p("run", "trajectory.tum"), "1.0 0 0 0 0 0 0 1\n")
    return ["view", c.p("run"), "--bind", "203.0.113.7:8080", "--token", "t", "--seconds", "0"]


@case("view: a ground truth that is not a trajectory", 1, "gt.tum:1", out=None)
def _(c):
    c.write(c.p("run", "trajectory.tum"), "1.0 0 0 0 0 0 0 1\n")
    c.write(c.p("gt.tum"), "1.0 0 0 zero 0 0 0 1\n")
    return ["view", c.p("run"), "--groundtruth", c.p("gt.tum"), "--seconds", "0"]


@case("slam --serve with a run list is a usage error", 64, "--serve applies to one run")
def _(c):
    c.write(c.p("runs.json"), '{"schema": "firebot.slam-runs/1", "runs": []}')
    return ["slam", "--runs", c.p("runs.json"), "--serve", "--out", c.p("slam")]


# ---- usage errors ---------------------------------------------------------------
@case("make-tiny --pairs 0 is a usage error", 64, "--pairs")
def _(c):
    return ["make-tiny", "--out", c.p("t"), "--pairs", "0"]


@case("make-tiny --bit-depth 12 is a usage error", 64, "--bit-depth")
def _(c):
    return ["make-tiny", "--out", c.p("t"), "--bit-depth", "12"]


# ---- import -------------------------------------------------------------------
@case("import ros2bag: the bag folder missing", 1, "no_such_bag", out="imported")
def _(c):
    return ["import", "ros2bag", c.p("no_such_bag"), "--out", c.p("imported"), "--left", "/a", "--right", "/b"]


@case("import ros2bag: a .db3 that is not SQLite", 1, "junk.db3", out="imported")
def _(c):
    c.write(c.p("bag", "junk.db3"), os.urandom(4096))
    return ["import", "ros2bag", c.p("bag", "junk.db3"), "--out", c.p("imported"), "--left", "/a", "--right", "/b"]


@case("import rosbag: a bag of junk", 1, "junk.bag", out="imported")
def _(c):
    c.write(c.p("junk.bag"), os.urandom(4096))
    return ["import", "rosbag", c.p("junk.bag"), "--out", c.p("imported"), "--left", "/a", "--right", "/b"]


@case("import images: the left folder missing", 1, "no_such_left", out="imported")
def _(c):
    c.tiny()
    return ["import", "images", "--left", c.p("no_such_left"), "--right", c.s("mav0", "cam1", "data"), "--out", c.p("imported")]


@case("import images: camera_info with zero focal length", 1, "info.yaml: ", out="imported")
def _(c):
    c.tiny()
    info = ("image_width: 160\nimage_height: 128\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [0, 0, 80, 0, 0, 64, 0, 0, 1]\n"
            "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0, 0, 0, 0, 0]\n"
            "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
            "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [0, 0, 80, 0, 0, 0, 64, 0, 0, 0, 1, 0]\n")
    c.write(c.p("left_info.yaml"), info); c.write(c.p("right_info.yaml"), info)
    return ["import", "images", "--left", c.s("mav0", "cam0", "data"), "--right", c.s("mav0", "cam1", "data"),
            "--calib", c.p("left_info.yaml"), "--calib", c.p("right_info.yaml"), "--out", c.p("imported"), "--quiet"]


@case("import ros2bag: an image message cut short", 1, "ros2 /cam0/image_raw #", out="imported")
def _(c):
    if not c.bags:
        return None
    c.tiny()
    subprocess.run([c.bags, c.seq, c.p("rec.bag"), c.p("ros2")], check=True, capture_output=True)
    import sqlite3
    db = next(os.path.join(c.p("ros2"), f) for f in os.listdir(c.p("ros2")) if f.endswith(".db3"))
    con = sqlite3.connect(db)
    con.execute("UPDATE messages SET data = substr(data, 1, 40) WHERE id = (SELECT MIN(m.id) FROM messages m JOIN topics t "
                "ON m.topic_id = t.id WHERE t.name = '/cam0/image_raw')")
    con.commit(); con.close()
    return ["import", "ros2bag", c.p("ros2"), "--out", c.p("imported"), "--left", "/cam0/image_raw",
            "--right", "/cam1/image_raw", "--quiet"]


# ---- the runner ---------------------------------------------------------------
def output_is_honest(path):
    """No half-written output that looks complete: JSON files there say
    completed: false or a status that is not ok."""
    if not os.path.exists(path):
        return True, ""
    files = [path] if os.path.isfile(path) else [os.path.join(r, f) for r, _, fs in os.walk(path) for f in fs]
    for f in files:
        if not f.endswith(".json"):
            continue
        try:
            with open(f) as fh:
                j = json.load(fh)
        except Exception:
            return False, "%s: not valid JSON" % f
        if isinstance(j, dict) and (j.get("completed") is False or j.get("status") not in (None, "ok", "complete", "completed")):
            continue
        if isinstance(j, dict) and "completed" not in j and "status" not in j:
            continue  # a file that makes no claim (a config copy)
        return False, "%s claims to be complete" % f
    return True, ""


def main():
    args = sys.argv[1:]
    if not args:
        print(__doc__, file=sys.stderr)
        return 64
    firebot = os.path.abspath(args.pop(0))
    markdown = "--markdown" in args
    if markdown:
        args.remove("--markdown")
    only = None
    if "-k" in args:
        i = args.index("-k"); only = args[i + 1]; del args[i:i + 2]
    bags = os.path.abspath(args[0]) if args else None
    if markdown:
        print("# Bad-input catalogue\n")
        print("Generated by `tests/bad_inputs/bad_inputs.py FIREBOT --markdown`; run as the CTest")
        print("`bad inputs: catalogue`. Each case: the setup (a `firebot make-tiny` fixture, edited), the command,")
        print("the exit code (1 bad input or config, 64 usage error; never 2, an internal error, or a signal) and a")
        print("fragment of the `error:` message, which names the file or parameter. After a failure the output")
        print("holds nothing that claims to be complete.\n")
        for n, row in enumerate(CASES, 1):
            frag = row["fragment"].replace("`", "'")
            print("%d. **%s**: exit %d%s" % (n, row["name"], row["exit"], (", message has `%s`" % frag) if frag else ""))
        print("\n%d cases." % len(CASES))
        return 0

    start = time.time()
    root = tempfile.mkdtemp(prefix="firebot_bad_inputs_")
    failures = 0
    try:
        fixtures = {"firebot": firebot}
        for kind, extra in (("tiny16", ["--pairs", "3"]), ("tiny8", ["--pairs", "3", "--bit-depth", "8"]), ("tiny1", ["--pairs", "1"])):
            fixtures[kind] = os.path.join(root, "_" + kind)
            subprocess.run([firebot, "make-tiny", "--out", fixtures[kind]] + extra, check=True, capture_output=True)
        ran = 0
        for row in CASES:
            if only and only not in row["name"]:
                continue
            c = Ctx(root, fixtures, row["name"])
            c.bags = bags
            argv = row["setup"](c)
            if argv is None:
                print("skip - %s (needs make_test_bags)" % row["name"])
                continue
            ran += 1
            t0 = time.time()
            p = subprocess.run([firebot] + argv, capture_output=True, text=True, errors="replace", timeout=60)
            err = p.stderr.strip()
            problems = []
            if p.returncode != row["exit"]:
                problems.append("exit %d, expected %d" % (p.returncode, row["exit"]))
            if row["fragment"] and row["fragment"] not in err:
                problems.append("message lacks %r" % row["fragment"])
            if row["exit"] != 0 and not err.startswith("error:") and "\nerror:" not in err:
                problems.append("no 'error:' line")
            if row["exit"] != 0 and row["out"]:
                ok, why = output_is_honest(c.p(row["out"]))
                if not ok:
                    problems.append(why)
            if problems:
                failures += 1
                print("FAIL - %s: %s\n       %s\n       stderr: %s" % (row["name"], "; ".join(problems),
                                                                    " ".join(argv), err[-600:]))
            else:
                print("ok   - %s (%.2fs)" % (row["name"], time.time() - t0))
        print("bad_inputs: %d cases, %d failed, %.1fs" % (ran, failures, time.time() - start))
    finally:
        shutil.rmtree(root, ignore_errors=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
