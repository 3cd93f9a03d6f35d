#include "harness/data/io.hpp"

#include <fmt/format.h>

#include <cctype>
#include <charconv>
#include <cstdio>
#include <memory>
#include <cmath>
#include <Eigen/Dense>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa {
namespace fs = std::filesystem;

namespace {

std::string trim(const std::string& s) {
  std::size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  std::size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

// Parses one number; strtod accepts "1e-3", "-0", "inf" is rejected below.
bool parse_double(const std::string& tok, double& out) {
  if (tok.empty()) return false;
  char* end = nullptr;
  out = std::strtod(tok.c_str(), &end);
  return end == tok.c_str() + tok.size() && std::isfinite(out);
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::string cur;
  std::istringstream in(text);
  while (std::getline(in, cur)) lines.push_back(cur);
  return lines;
}

std::vector<std::string> split_ws(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string tok;
  while (in >> tok) out.push_back(tok);
  return out;
}

std::vector<std::string> split_comma(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    std::size_t p = s.find(',', start);
    out.push_back(trim(s.substr(start, p == std::string::npos ? std::string::npos : p - start)));
    if (p == std::string::npos) break;
    start = p + 1;
  }
  return out;
}

std::string where_line(const fs::path& path, int line) { return fmt::format("{}:{}", path.string(), line); }

// KITTI's poses are printed with 6-7 significant digits: their rotations are orthonormal to about
// 1e-6; a tolerance well above that and well below any real distortion.
constexpr double kRotationTolerance = 1e-3;

}  // namespace

int CsvTable::column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  return -1;
}

CsvTable read_csv(const fs::path& path, const std::vector<std::string>& required) {
  CsvTable t;
  t.path = path.string();
  auto lines = split_lines(read_text_file(path));
  std::size_t i = 0;
  while (i < lines.size() && trim(lines[i]).empty()) ++i;
  if (i == lines.size()) throw InputError(path.string(), "an empty file", "a header line with columns " + fmt::format("{}", fmt::join(required, ",")));
  t.header = split_comma(trim(lines[i]));
  for (const auto& r : required)
    if (t.column(r) < 0)
      throw InputError(where_line(path, static_cast<int>(i) + 1), "header \"" + trim(lines[i]) + "\"",
                       "a header with the columns " + fmt::format("{}", fmt::join(required, ",")));
  for (++i; i < lines.size(); ++i) {
    std::string l = trim(lines[i]);
    if (l.empty() || l[0] == '#') continue;
    auto cells = split_comma(l);
    int ln = static_cast<int>(i) + 1;
    if (cells.size() != t.header.size())
      throw InputError(where_line(path, ln), fmt::format("{} fields", cells.size()),
                       fmt::format("{} fields ({})", t.header.size(), fmt::join(t.header, ",")));
    std::vector<double> row(cells.size());
    for (std::size_t c = 0; c < cells.size(); ++c)
      if (!parse_double(cells[c], row[c]))
        throw InputError(where_line(path, ln), fmt::format("\"{}\" in column {}", cells[c], t.header[c]), "a finite number");
    t.rows.push_back(std::move(row));
    t.line.push_back(ln);
  }
  return t;
}

StereoCalibration make_stereo_calibration(double fx, double fy, double cx, double cy, double baseline) {
  StereoCalibration c;
  c.fx = fx;
  c.fy = fy;
  c.cx = cx;
  c.cy = cy;
  c.baseline = baseline;
  c.P0 << fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0;
  c.P1 = c.P0;
  c.P1(0, 3) = -fx * baseline;
  return c;
}

StereoCalibration read_kitti_calibration(const fs::path& path) {
  auto lines = split_lines(read_text_file(path));
  bool have0 = false, have1 = false;
  int line0 = 0, line1 = 0;
  Pose34 P0, P1;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    std::string l = trim(lines[i]);
    if (l.empty()) continue;
    int ln = static_cast<int>(i) + 1;
    auto colon = l.find(':');
    if (colon == std::string::npos)
      throw InputError(where_line(path, ln), "\"" + l.substr(0, 40) + "\"", "a line \"NAME: numbers\" (P0: 12 numbers)");
    std::string key = trim(l.substr(0, colon));
    auto toks = split_ws(l.substr(colon + 1));
    if (key != "P0" && key != "P1") continue;  // P2, P3, Tr and others are not needed here
    // A second P0 or P1 replaced the first silently (issue 23).
    if ((key == "P0" && have0) || (key == "P1" && have1))
      throw InputError(where_line(path, ln), fmt::format("a second {} line (the first is line {})", key, key == "P0" ? line0 : line1),
                       "one " + key + " line");
    (key == "P0" ? line0 : line1) = ln;
    if (toks.size() != 12)
      throw InputError(where_line(path, ln), fmt::format("{} numbers after {}", toks.size(), key), "12 numbers (a 3x4 matrix, row-major)");
    Pose34& P = key == "P0" ? P0 : P1;
    for (int k = 0; k < 12; ++k) {
      double v;
      if (!parse_double(toks[k], v))
        throw InputError(where_line(path, ln), fmt::format("\"{}\" (number {} of {})", toks[k], k + 1, key), "a finite number");
      P(k / 4, k % 4) = v;
    }
    (key == "P0" ? have0 : have1) = true;
  }
  if (!have0 || !have1)
    throw InputError(path.string(), have0 ? "no P1 line" : "no P0 line", "both P0 and P1 (KITTI calib.txt)");
  StereoCalibration c;
  c.P0 = P0;
  c.P1 = P1;
  c.fx = P0(0, 0);
  c.fy = P0(1, 1);
  c.cx = P0(0, 2);
  c.cy = P0(1, 2);
  if (!(c.fx > 0) || !(c.fy > 0))
    throw InputError(path.string() + ": P0", fmt::format("fx = {}, fy = {}", c.fx, c.fy), "positive focal lengths");
  // P1 = K [I | -b e_x] for rectified KITTI pairs, so P1(0,3) = -fx*b (relative to P0's column).
  c.baseline = -(P1(0, 3) - P0(0, 3)) / c.fx;
  return c;
}

std::string format_kitti_calibration(const StereoCalibration& calib) {
  std::string out;
  auto line = [&](const char* name, const Pose34& P) {
    out += name;
    out += ":";
    for (int k = 0; k < 12; ++k) out += fmt::format(" {:.12e}", P(k / 4, k % 4));
    out += "\n";
  };
  line("P0", calib.P0);
  line("P1", calib.P1);
  line("P2", calib.P0);
  line("P3", calib.P1);
  return out;
}

std::vector<double> read_kitti_times(const fs::path& path) {
  auto lines = split_lines(read_text_file(path));
  std::vector<double> t;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    std::string l = trim(lines[i]);
    if (l.empty()) continue;
    double v;
    if (!parse_double(l, v))
      throw InputError(where_line(path, static_cast<int>(i) + 1), "\"" + l.substr(0, 40) + "\"", "one timestamp in seconds per line");
    if (!t.empty() && !(v > t.back()))
      throw InputError(where_line(path, static_cast<int>(i) + 1), fmt::format("time {}", v),
                       fmt::format("a time after the previous line's {} (timestamps strictly increasing)", t.back()));
    t.push_back(v);
  }
  return t;
}

std::vector<Pose34> read_kitti_poses(const fs::path& path) {
  auto lines = split_lines(read_text_file(path));
  std::vector<Pose34> poses;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    std::string l = trim(lines[i]);
    if (l.empty() || l[0] == '#') continue;
    auto toks = split_ws(l);
    int ln = static_cast<int>(i) + 1;
    if (toks.size() != 12)
      throw InputError(where_line(path, ln), fmt::format("{} numbers", toks.size()), "12 numbers (a 3x4 pose, row-major)");
    Pose34 P;
    for (int k = 0; k < 12; ++k) {
      double v;
      if (!parse_double(toks[k], v))
        throw InputError(where_line(path, ln), fmt::format("\"{}\" (number {})", toks[k], k + 1), "a finite number");
      P(k / 4, k % 4) = v;
    }
    // The left 3x3 block must be a rotation: orthonormal with determinant +1 (a scaled or
    // sheared matrix passed and skewed every error computed from it).
    const Eigen::Matrix3d R = P.leftCols<3>();
    const double off = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (!(off <= kRotationTolerance) || !(R.determinant() > 0))
      throw InputError(where_line(path, ln), fmt::format("a rotation part with max |R^T R - I| = {:.3g} and determinant {:.3g}", off, R.determinant()),
                       fmt::format("a rotation matrix (orthonormal within {}, determinant +1)", kRotationTolerance));
    poses.push_back(P);
  }
  return poses;
}

std::string format_kitti_pose(const Pose34& p) {
  std::string out;
  for (int k = 0; k < 12; ++k) out += fmt::format("{}{:.9e}", k ? " " : "", p(k / 4, k % 4));
  out += "\n";
  return out;
}

namespace {

std::uint32_t be16(const unsigned char* p) { return (std::uint32_t(p[0]) << 8) | p[1]; }
std::uint32_t be32(const unsigned char* p) { return (be16(p) << 16) | be16(p + 2); }

// Width and height from a PNG, JPEG or PNM header without decoding; false for other formats or a
// header too short to say (the decoder then judges the file).
bool header_size(std::FILE* f, std::string& kind, std::uint64_t& w, std::uint64_t& h) {
  unsigned char b[32] = {};
  const std::size_t n = std::fread(b, 1, sizeof b, f);
  static const unsigned char png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (n >= 24 && std::equal(png, png + 8, b) && std::equal(b + 12, b + 16, "IHDR")) {
    kind = "PNG";
    w = be32(b + 16);
    h = be32(b + 20);
    return true;
  }
  if (n >= 4 && b[0] == 0xff && b[1] == 0xd8) {
    // JPEG: walk the segments to the first start-of-frame marker (C0-CF except C4, C8, CC).
    long pos = 2;
    for (int k = 0; k < 1000; ++k) {
      unsigned char m[9];
      if (std::fseek(f, pos, SEEK_SET) != 0 || std::fread(m, 1, 4, f) != 4 || m[0] != 0xff) return false;
      const unsigned char t = m[1];
      if (t >= 0xc0 && t <= 0xcf && t != 0xc4 && t != 0xc8 && t != 0xcc) {
        if (std::fread(m + 4, 1, 5, f) != 5) return false;
        kind = "JPEG";
        h = be16(m + 5);
        w = be16(m + 7);
        return true;
      }
      if (t == 0xd9 || t == 0xda) return false;
      pos += 2 + long(be16(m + 2));
    }
    return false;
  }
  if (n >= 3 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6') {
    // PNM: magic, then width and height as decimal tokens; '#' comments to the end of a line.
    std::fseek(f, 2, SEEK_SET);
    std::uint64_t v[2] = {0, 0};
    for (int k = 0; k < 2; ++k) {
      int c = std::fgetc(f);
      while (c != EOF && (std::isspace(c) || c == '#')) {
        if (c == '#')
          while (c != EOF && c != '\n') c = std::fgetc(f);
        c = std::fgetc(f);
      }
      int digits = 0;
      while (c != EOF && std::isdigit(c) && digits < 12) {
        v[k] = v[k] * 10 + std::uint64_t(c - '0');
        ++digits;
        c = std::fgetc(f);
      }
      if (digits == 0) return false;
    }
    kind = "PNM";
    w = v[0];
    h = v[1];
    return true;
  }
  return false;
}

}  // namespace

void check_image_header(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path.string(), "no such file", "an image file");
  if (!fs::is_regular_file(path, ec)) throw InputError(path.string(), "not a regular file", "an image file");
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw InputError(path.string(), "an unreadable file", "a readable image file");
  std::string kind;
  std::uint64_t w = 0, h = 0;
  if (!header_size(f.get(), kind, w, h)) return;
  if (w == 0 || h == 0 || w > kMaxImageSide || h > kMaxImageSide || w * h > kMaxImagePixels)
    throw InputError(path.string(), fmt::format("a {} header claiming {}x{} pixels", kind, w, h),
                     fmt::format("an image of at least 1x1 and at most {} pixels on a side and {} pixels in all", kMaxImageSide, kMaxImagePixels));
}

cv::Mat read_image_checked(const fs::path& path, int flags) {
  check_image_header(path);
  try {
    return cv::imread(path.string(), flags);
  } catch (const cv::Exception& e) {
    throw InputError(path.string(), "an image OpenCV cannot decode (" + std::string(e.err) + ")", "a PNG/JPEG image OpenCV can decode");
  }
}

cv::Mat load_grey_image(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path.string(), "no such file", "an image file");
  cv::Mat img = read_image_checked(path, cv::IMREAD_UNCHANGED);
  if (img.empty()) throw InputError(path.string(), "an unreadable or corrupt image", "a PNG/JPEG image OpenCV can decode");
  try {
    if (img.depth() != CV_8U) {
      if (img.depth() == CV_16U) {
        img.convertTo(img, CV_8U, 1.0 / 257.0);
      } else {
        throw InputError(path.string(), "an image of depth " + std::to_string(img.depth()), "an 8-bit or 16-bit image");
      }
    }
    if (img.channels() == 3) cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
    else if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2GRAY);
  } catch (const cv::Exception& e) {
    throw InputError(path.string(), "an image OpenCV cannot convert to grey (" + std::string(e.err) + ")", "a grey, BGR or BGRA image");
  }
  return img;
}

std::string encode_png(const cv::Mat& image) {
  std::vector<uchar> buf;
  // Compression level 1: the generator's speed matters more than a few % of disk.
  if (!cv::imencode(".png", image, buf, {cv::IMWRITE_PNG_COMPRESSION, 1}))
    throw std::runtime_error("PNG encoding failed");
  return std::string(buf.begin(), buf.end());
}

Pose34 planar_pose(double x, double y, double yaw) {
  Pose34 p = Pose34::Zero();
  double c = std::cos(yaw), s = std::sin(yaw);
  p(0, 0) = c;
  p(0, 1) = -s;
  p(1, 0) = s;
  p(1, 1) = c;
  p(2, 2) = 1;
  p(0, 3) = x;
  p(1, 3) = y;
  return p;
}

}  // namespace adequa
