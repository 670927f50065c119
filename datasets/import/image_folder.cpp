#include "datasets/import/image_folder.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdlib>
#include <cmath>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/progress.h"

namespace firebot {
namespace fs = std::filesystem;

namespace {

bool is_image_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".tif" || ext == ".tiff" || ext == ".pgm";
}

std::vector<fs::path> image_files(const fs::path& folder, const std::string& role) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    throw DataError(folder, std::string(fs::exists(folder, ec) ? "is not a folder" : "not found") + " (" + role + ")");
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder))
    if (entry.is_regular_file() && is_image_file(entry.path())) files.push_back(entry.path());
  if (files.empty()) throw DataError(folder, "holds no .png, .tif, .tiff or .pgm image (" + role + ")");
  // Names with numbers of different lengths (frame_9, frame_10) sort by the number.
  std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
    const std::string na = number_in_name(a), nb = number_in_name(b);
    if (!na.empty() && !nb.empty() && na != nb) {
      // strtod: a run of digits too long for a double is +inf, not out_of_range
      const double da = std::strtod(na.c_str(), nullptr), db = std::strtod(nb.c_str(), nullptr);
      if (da != db) return da < db;
    }
    return a.filename() < b.filename();
  });
  return files;
}

// The leading integer of `digits` times `unit_ns`; a ConfigError naming
// `where` when it does not fit in 64-bit nanoseconds (a long run of digits in
// a file name, or a stamps file in the wrong unit), where std::stoll threw
// std::out_of_range and the multiplication could overflow.
TimestampNs checked_ns(const std::string& digits, long long unit_ns, const std::string& where) {
  long long value = 0;
  TimestampNs ns = 0;
  const char* begin = digits.data();
  const auto parsed = std::from_chars(begin, begin + digits.size(), value);
  if (parsed.ec == std::errc::result_out_of_range || __builtin_mul_overflow(value, unit_ns, &ns))
    throw ConfigError(where + ": the timestamp " + digits.substr(0, 40) + (digits.size() > 40 ? "..." : "") +
                      " does not fit in 64-bit nanoseconds; pass --stamps FILE with seconds or --rate HZ");
  return ns;
}

// "12.25" seconds to ns without the rounding of a double for long epochs.
TimestampNs decimal_seconds_to_ns(const std::string& text, const std::string& where) {
  const std::size_t dot = text.find('.');
  const std::string whole = text.substr(0, dot);
  std::string frac = dot == std::string::npos ? "" : text.substr(dot + 1);
  frac = (frac + "000000000").substr(0, 9);
  TimestampNs ns = 0;
  if (__builtin_add_overflow(checked_ns(whole.empty() ? "0" : whole, 1'000'000'000LL, where),
                             checked_ns(frac, 1, where), &ns))
    throw ConfigError(where + ": the timestamp " + text + " does not fit in 64-bit nanoseconds");
  return ns;
}

double median_interval(const std::vector<long double>& values) {
  std::vector<long double> d;
  for (std::size_t i = 1; i < values.size(); ++i) d.push_back(values[i] - values[i - 1]);
  if (d.empty()) return 0.0;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return static_cast<double>(d[d.size() / 2]);
}

struct Unit {
  const char* name;
  long long ns;
};
constexpr Unit kUnits[] = {{"ns", 1}, {"us", 1000}, {"ms", 1'000'000}, {"s", 1'000'000'000}};

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> fields;
  std::string current;
  for (const char c : line) {
    if (c == ',' || c == ' ' || c == '\t' || c == ';') {
      if (!current.empty()) fields.push_back(current);
      current.clear();
    } else if (c != '\r') {
      current += c;
    }
  }
  if (!current.empty()) fields.push_back(current);
  return fields;
}

bool looks_numeric(const std::string& s) {
  bool digit = false;
  for (const char c : s) {
    if (std::isdigit(static_cast<unsigned char>(c)))
      digit = true;
    else if (c != '.')
      return false;
  }
  return digit && std::count(s.begin(), s.end(), '.') <= 1;
}

struct StampsFile {
  std::vector<std::string> in_order;             // lines with a number only
  std::map<std::string, std::string> by_name;    // file name -> number
};

StampsFile read_stamps_file(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw DataError(file, "cannot be opened (--stamps)");
  StampsFile result;
  std::string line;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    if (n == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
    const std::vector<std::string> fields = split_fields(line);
    if (fields.empty() || fields[0][0] == '#') continue;
    if (fields.size() == 1 && looks_numeric(fields[0])) {
      result.in_order.push_back(fields[0]);
    } else if (fields.size() == 2 && looks_numeric(fields[0])) {
      result.by_name[fs::path(fields[1]).filename().string()] = fields[0];
    } else if (fields.size() == 2 && looks_numeric(fields[1])) {
      result.by_name[fs::path(fields[0]).filename().string()] = fields[1];
    } else {
      throw DataError(file, n, "expected 'timestamp' or 'timestamp,filename', found '" + line + "'");
    }
  }
  if (!result.in_order.empty() && !result.by_name.empty())
    throw DataError(file, "mixes lines with and without file names");
  return result;
}

struct CameraStamps {
  std::vector<fs::path> files;
  std::vector<TimestampNs> stamps;
  std::string how;
};

CameraStamps camera_stamps(const fs::path& folder, const std::string& role, const ImageFolderOptions& options,
                           const StampsFile* stamps_file) {
  CameraStamps cam;
  cam.files = image_files(folder, role);
  if (stamps_file && !stamps_file->by_name.empty()) {
    std::vector<std::string> numbers;
    std::vector<fs::path> kept;
    for (const fs::path& f : cam.files) {
      const auto it = stamps_file->by_name.find(f.filename().string());
      if (it == stamps_file->by_name.end()) continue;
      numbers.push_back(it->second);
      kept.push_back(f);
    }
    if (kept.empty())
      throw DataError(options.stamps_file, "names none of the images in " + folder.string());
    cam.files = kept;
    const StampsGuess g = stamps_from_numbers(numbers, options.stamps_file.string());
    cam.stamps = g.stamps;
    cam.how = "from " + options.stamps_file.filename().string() + " by file name, in " + g.unit;
  } else if (stamps_file) {
    if (stamps_file->in_order.size() != cam.files.size())
      throw DataError(options.stamps_file, "has " + std::to_string(stamps_file->in_order.size()) + " timestamps, " +
                                               folder.string() + " " + std::to_string(cam.files.size()) + " images");
    const StampsGuess g = stamps_from_numbers(stamps_file->in_order, options.stamps_file.string());
    cam.stamps = g.stamps;
    cam.how = "from " + options.stamps_file.filename().string() + " in file-name order, in " + g.unit;
  } else if (options.rate_hz > 0) {
    for (std::size_t i = 0; i < cam.files.size(); ++i)
      cam.stamps.push_back(static_cast<TimestampNs>(std::llround(static_cast<double>(i) * 1e9 / options.rate_hz)));
    cam.how = "index / " + std::to_string(options.rate_hz) + " Hz";
  } else {
    std::vector<std::string> numbers;
    for (const fs::path& f : cam.files) {
      const std::string n = number_in_name(f);
      if (n.empty())
        throw DataError(f, "has no number in its name to take a timestamp from; pass --stamps FILE or --rate HZ");
      numbers.push_back(n);
    }
    const StampsGuess g = stamps_from_numbers(numbers, folder.string());
    cam.stamps = g.stamps;
    cam.how = "from the file names, in " + g.unit;
  }
  return cam;
}

}  // namespace

std::string number_in_name(const fs::path& file) {
  const std::string stem = file.stem().string();
  std::string best, current;
  bool dot = false;
  auto close_run = [&] {
    while (!current.empty() && current.back() == '.') current.pop_back();
    if (current.size() > best.size()) best = current;
    current.clear();
    dot = false;
  };
  for (const char c : stem) {
    if (std::isdigit(static_cast<unsigned char>(c))) {
      current += c;
    } else if (c == '.' && !dot && !current.empty()) {
      current += c;
      dot = true;
    } else {
      close_run();
    }
  }
  close_run();
  return best;
}

StampsGuess stamps_from_numbers(const std::vector<std::string>& numbers, const std::string& where) {
  StampsGuess guess;
  if (numbers.empty()) return guess;
  const bool decimal = std::any_of(numbers.begin(), numbers.end(),
                                   [](const std::string& s) { return s.find('.') != std::string::npos; });
  if (decimal) {
    for (const std::string& s : numbers) guess.stamps.push_back(decimal_seconds_to_ns(s, where));
    guess.unit = "s";
    return guess;
  }
  std::vector<long double> values;
  for (const std::string& s : numbers) values.push_back(std::strtold(s.c_str(), nullptr));  // no out_of_range
  std::sort(values.begin(), values.end());
  const Unit* unit = nullptr;
  if (values.size() < 2) {
    // One image: only its size can tell (epoch stamps: 19 digits ns, 16 us, 13 ms).
    const long double v = values.front();
    unit = v >= 1e17L ? &kUnits[0] : v >= 1e14L ? &kUnits[1] : v >= 1e11L ? &kUnits[2] : &kUnits[3];
  } else {
    const double step = median_interval(values);
    if (step <= 1.0)
      throw ConfigError(where + ": the numbers in the file names (" + numbers.front() + ", ...) step by " +
                        std::to_string(static_cast<long long>(step)) +
                        ": frame numbers, not timestamps; pass --rate HZ or --stamps FILE");
    // The unit that gives a frame interval of a thermal camera: 2.5 ms to
    // 1 s (1-400 Hz); the size of the numbers cannot tell, since relative
    // stamps (from 0, or from 1 s) are as common as epochs.
    for (const Unit& u : kUnits) {
      const double seconds = step * static_cast<double>(u.ns) * 1e-9;
      if (seconds >= 2.5e-3 && seconds <= 1.0) {
        unit = &u;
        break;
      }
    }
    if (!unit)
      throw ConfigError(where + ": cannot tell the unit of the timestamps (median step " + std::to_string(step) +
                        "); pass --stamps FILE with seconds or --rate HZ");
  }
  for (const std::string& s : numbers) guess.stamps.push_back(checked_ns(s, unit->ns, where));
  guess.unit = unit->name;
  return guess;
}

void import_image_folders(const ImageFolderOptions& options, ImportSink& sink, int progress) {
  StampsFile stamps;
  if (!options.stamps_file.empty()) stamps = read_stamps_file(options.stamps_file);
  const StampsFile* stamps_ptr = options.stamps_file.empty() ? nullptr : &stamps;
  const CameraStamps cams[2] = {camera_stamps(options.left, "--left", options, stamps_ptr),
                                camera_stamps(options.right, "--right", options, stamps_ptr)};
  sink.source_info()["format"] = "image folders";
  sink.source_info()["stamps"] = {{"left", cams[0].how}, {"right", cams[1].how}};

  if (!options.imu_csv.empty()) {
    std::vector<std::string> warnings;
    const std::vector<ImuSample> imu = read_imu_csv_tolerant(options.imu_csv, warnings);
    // Every line malformed (wrong column count, say) imported no IMU at all
    // with exit 0 and a complete import.json (tests/bad_inputs): an --imu the
    // user gave that yields no sample is an error, not a listed problem.
    if (imu.empty())
      throw DataError(options.imu_csv, "no IMU sample could be read" + (warnings.empty() ? std::string() : ": " + warnings.front()));
    for (const std::string& w : warnings) sink.problem("IMU file damaged", w);
    for (std::size_t i = 0; i < imu.size(); ++i)
      sink.add_imu(imu[i], options.imu_csv.string() + " sample " + std::to_string(i + 1));
  }

  // Both cameras in time order, merged, so the sink pairs as it goes.
  std::vector<std::size_t> order[2];
  for (int c = 0; c < 2; ++c) {
    order[c].resize(cams[c].files.size());
    for (std::size_t i = 0; i < order[c].size(); ++i) order[c][i] = i;
    std::stable_sort(order[c].begin(), order[c].end(),
                     [&](std::size_t a, std::size_t b) { return cams[c].stamps[a] < cams[c].stamps[b]; });
  }
  Progress bar("import", cams[0].files.size() + cams[1].files.size(), progress);
  std::size_t next[2] = {0, 0};
  while (next[0] < order[0].size() || next[1] < order[1].size()) {
    int c = 0;
    if (next[0] >= order[0].size())
      c = 1;
    else if (next[1] < order[1].size() && cams[1].stamps[order[1][next[1]]] < cams[0].stamps[order[0][next[0]]])
      c = 1;
    const std::size_t i = order[c][next[c]++];
    const fs::path& file = cams[c].files[i];
    cv::Mat image;
    try {
      image = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception&) {
      image.release();  // reported below as unreadable
    }
    bar.advance();
    if (image.empty()) {
      sink.problem("unreadable image", file.string() + ": cannot be decoded (truncated or not an image); skipped");
      continue;
    }
    sink.add_image(c, cams[c].stamps[i], std::move(image), file.string());
  }
  bar.finish();
}

}  // namespace firebot
