#include "harness/data/readers.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <map>
#include <opencv2/imgproc.hpp>

#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa {
namespace fs = std::filesystem;

namespace {

// The frame images of a folder: NNNNNN.png files numbered contiguously from 0. A gap is an error
// naming the first missing file (a sequence with a hole cannot be replayed in order).
std::vector<fs::path> list_numbered_images(const fs::path& dir, bool allow_gaps, std::size_t expect = 0) {
  std::map<long long, fs::path> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file()) continue;
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (ext != ".png" && ext != ".jpg" && ext != ".jpeg" && ext != ".pgm") continue;
    std::string stem = e.path().stem().string();
    if (stem.empty() || !std::all_of(stem.begin(), stem.end(), [](unsigned char c) { return std::isdigit(c); })) continue;
    long long k = 0;
    auto [end, err] = std::from_chars(stem.data(), stem.data() + stem.size(), k);
    if (err != std::errc() || end != stem.data() + stem.size() || k > 99999999)
      throw InputError(e.path().string(), "frame number " + stem, "frames numbered from 000000 (at most 99999999)");
    found[k] = e.path();
  }
  if (ec) throw InputError(dir.string(), "an unreadable folder (" + ec.message() + ")", "a readable image folder");
  std::vector<fs::path> out;
  if (allow_gaps) {
    out.resize(expect);
    for (auto& [k, p] : found)
      if (k >= 0 && static_cast<std::size_t>(k) < expect) out[k] = p;
    return out;
  }
  long long next = 0;
  for (auto& [k, p] : found) {
    if (k != next)
      throw InputError((dir / fmt::format("{:06d}.png", next)).string(), "no such file",
                       fmt::format("frames numbered contiguously from 000000 (the next one found is {})", p.filename().string()));
    out.push_back(p);
    ++next;
  }
  return out;
}

cv::Mat load_checked(const fs::path& p, cv::Size& size, std::mutex& mu) {
  cv::Mat img = load_grey_image(p);
  std::lock_guard<std::mutex> lock(mu);
  if (size.width == 0) size = img.size();
  else if (img.size() != size)
    throw InputError(p.string(), fmt::format("an image of {}x{}", img.cols, img.rows),
                     fmt::format("{}x{} like the first frame", size.width, size.height));
  return img;
}

void check_frames_column(const CsvTable& t, int col) {
  for (std::size_t r = 0; r < t.rows.size(); ++r)
    if (t.rows[r][col] != static_cast<double>(r))
      throw InputError(fmt::format("{}:{}", t.path, t.line[r]), fmt::format("frame {}", t.rows[r][col]),
                       fmt::format("frame {} (rows in frame order from 0)", r));
}

}  // namespace

void read_odometry_csv(const fs::path& path, std::vector<double>& times, std::vector<Odometry>& odo) {
  CsvTable t = read_csv(path, {"frame", "time", "v", "omega"});
  int cf = t.column("frame"), ct = t.column("time"), cv_ = t.column("v"), cw = t.column("omega");
  check_frames_column(t, cf);
  times.clear();
  odo.clear();
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    if (r > 0 && !(t.rows[r][ct] > times.back()))
      throw InputError(fmt::format("{}:{}", t.path, t.line[r]), fmt::format("time {}", t.rows[r][ct]),
                       fmt::format("a time after the previous row's {}", times.back()));
    times.push_back(t.rows[r][ct]);
    odo.push_back({t.rows[r][cv_], t.rows[r][cw]});
  }
}

void read_groundtruth_csv(const fs::path& path, std::vector<double>& times, std::vector<PlanarPoseRow>& gt) {
  CsvTable t = read_csv(path, {"frame", "time", "x", "y", "yaw"});
  int cf = t.column("frame"), ct = t.column("time"), cx = t.column("x"), cy = t.column("y"), cyaw = t.column("yaw");
  check_frames_column(t, cf);
  times.clear();
  gt.clear();
  for (const auto& row : t.rows) {
    times.push_back(row[ct]);
    gt.push_back({row[cx], row[cy], row[cyaw]});
  }
}

bool is_video_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  static const char* kExt[] = {".avi", ".mp4", ".mkv", ".mov", ".webm", ".mpg", ".mpeg", ".m4v", ".ogv"};
  return std::any_of(std::begin(kExt), std::end(kExt), [&](const char* e) { return ext == e; });
}

// ---------------------------------------------------------------------------------------- KITTI

KittiDataset::KittiDataset(const fs::path& dir) : dir_(dir) {
  std::error_code ec;
  if (!fs::is_directory(dir / "image_0", ec))
    throw InputError(dir.string(), "no image_0/ folder", "a KITTI odometry sequence (image_0/, calib.txt, times.txt)");
  left_ = list_numbered_images(dir / "image_0", false);
  if (left_.empty()) throw InputError((dir / "image_0").string(), "no NNNNNN.png images", "at least one frame");
  if (fs::is_directory(dir / "image_1", ec)) right_ = list_numbered_images(dir / "image_1", true, left_.size());
  else right_.assign(left_.size(), fs::path());
  calib_ = read_kitti_calibration(dir / "calib.txt");
  if (fs::exists(dir / "times.txt", ec)) {
    times_ = read_kitti_times(dir / "times.txt");
    if (times_.size() != left_.size())
      throw InputError((dir / "times.txt").string(), fmt::format("{} timestamps", times_.size()),
                       fmt::format("one per image in image_0/ ({} images)", left_.size()));
  } else {
    // KITTI sequences are recorded at 10 Hz; without times.txt the frames are assumed to be.
    times_from_file_ = false;
    for (std::size_t i = 0; i < left_.size(); ++i) times_.push_back(0.1 * static_cast<double>(i));
  }
  std::string nn = fs::absolute(dir).lexically_normal().filename().string();
  if (nn.empty()) nn = fs::absolute(dir).lexically_normal().parent_path().filename().string();
  std::vector<fs::path> candidates = {dir / "poses.txt", dir / "poses" / (nn + ".txt"), dir / ".." / ".." / "poses" / (nn + ".txt")};
  for (const auto& c : candidates) {
    if (fs::is_regular_file(c, ec)) {
      poses_path_ = c;
      poses_ = read_kitti_poses(c);
      if (poses_.size() != left_.size())
        throw InputError(c.string(), fmt::format("{} poses", poses_.size()),
                         fmt::format("one per image in image_0/ ({} images)", left_.size()));
      break;
    }
  }
  if (fs::is_regular_file(dir / "meta.json", ec)) meta_ = load_json_file(dir / "meta.json");
}

std::size_t KittiDataset::right_count() const {
  return static_cast<std::size_t>(std::count_if(right_.begin(), right_.end(), [](const fs::path& p) { return !p.empty(); }));
}

Frame KittiDataset::frame(std::size_t i) const {
  if (i >= left_.size()) throw std::out_of_range(fmt::format("frame {} of {} in {}", i, left_.size(), dir_.string()));
  Frame f;
  f.index = static_cast<std::int64_t>(i);
  f.timestamp = times_[i];
  f.left = load_checked(left_[i], size_, mu_);
  if (!right_[i].empty()) f.right = load_checked(right_[i], size_, mu_);
  if (!poses_.empty()) f.ground_truth = poses_[i];
  return f;
}

json KittiDataset::meta() const {
  json m = meta_.is_object() ? meta_ : json::object();
  m["reader"] = {{"kind", "kitti"},
                 {"frames", left_.size()},
                 {"right_images", right_count()},
                 {"times", times_from_file_ ? "times.txt" : "assumed 10 Hz (no times.txt)"},
                 {"ground_truth", poses_path_.empty() ? json(nullptr) : json(poses_path_.string())}};
  return m;
}

// ------------------------------------------------------------------------------------ panoramic

PanoramicDataset::PanoramicDataset(const fs::path& dir) : dir_(dir) {
  std::error_code ec;
  if (!fs::is_directory(dir / "images", ec))
    throw InputError(dir.string(), "no images/ folder", "a panoramic dataset (images/, odometry.csv)");
  images_ = list_numbered_images(dir / "images", false);
  if (images_.empty()) throw InputError((dir / "images").string(), "no NNNNNN.png images", "at least one frame");
  if (fs::exists(dir / "odometry.csv", ec)) {
    read_odometry_csv(dir / "odometry.csv", times_, odo_);
    if (odo_.size() != images_.size())
      throw InputError((dir / "odometry.csv").string(), fmt::format("{} rows", odo_.size()),
                       fmt::format("one row per image in images/ ({} images)", images_.size()));
  }
  if (fs::exists(dir / "groundtruth.csv", ec)) {
    std::vector<double> gt_times;
    read_groundtruth_csv(dir / "groundtruth.csv", gt_times, gt_);
    if (gt_.size() != images_.size())
      throw InputError((dir / "groundtruth.csv").string(), fmt::format("{} rows", gt_.size()),
                       fmt::format("one row per image in images/ ({} images)", images_.size()));
    if (times_.empty()) times_ = gt_times;
  }
  if (times_.empty())
    for (std::size_t i = 0; i < images_.size(); ++i) times_.push_back(0.1 * static_cast<double>(i));
  if (fs::is_regular_file(dir / "meta.json", ec)) meta_ = load_json_file(dir / "meta.json");
  else meta_ = json::object();
}

Frame PanoramicDataset::frame(std::size_t i) const {
  if (i >= images_.size()) throw std::out_of_range(fmt::format("frame {} of {} in {}", i, images_.size(), dir_.string()));
  Frame f;
  f.index = static_cast<std::int64_t>(i);
  f.timestamp = times_[i];
  f.left = load_checked(images_[i], size_, mu_);
  if (!odo_.empty()) f.odometry = odo_[i];
  if (!gt_.empty()) f.ground_truth = planar_pose(gt_[i].x, gt_[i].y, gt_[i].yaw);
  return f;
}

// ---------------------------------------------------------------------------------------- video

VideoDataset::VideoDataset(const fs::path& file) : file_(file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw InputError(file.string(), "no such file", "a video file");
  cap_ = open_video_source(file);
  if (!cap_) throw InputError(file.string(), "a file OpenCV's VideoCapture cannot open", "a readable video");
  fps_ = cap_->fps();
  double n = cap_->frame_count();
  if (n > 0) {
    count_ = static_cast<std::size_t>(n);
  } else {
    // Containers without a frame count: count by decoding once.
    cv::Mat m;
    while (cap_->read(m)) ++count_;
    cap_ = open_video_source(file);
  }
  if (count_ == 0) throw InputError(file.string(), "a video with no frames", "at least one frame");
  fs::path dir = file.parent_path();
  std::string stem = file.stem().string();
  for (fs::path c : {dir / (stem + ".odometry.csv"), dir / "odometry.csv"}) {
    if (fs::is_regular_file(c, ec)) {
      read_odometry_csv(c, times_, odo_);
      if (odo_.size() != count_)
        throw InputError(c.string(), fmt::format("{} rows", odo_.size()), fmt::format("one row per video frame ({} frames)", count_));
      meta_["odometry"] = c.string();
      break;
    }
  }
  for (fs::path c : {dir / (stem + ".groundtruth.csv"), dir / "groundtruth.csv"}) {
    if (fs::is_regular_file(c, ec)) {
      std::vector<double> t;
      read_groundtruth_csv(c, t, gt_);
      if (gt_.size() != count_)
        throw InputError(c.string(), fmt::format("{} rows", gt_.size()), fmt::format("one row per video frame ({} frames)", count_));
      if (times_.empty()) times_ = t;
      meta_["ground_truth"] = c.string();
      break;
    }
  }
  if (times_.empty()) {
    double dt = fps_ > 0 ? 1.0 / fps_ : 0.1;
    for (std::size_t i = 0; i < count_; ++i) times_.push_back(dt * static_cast<double>(i));
  }
  meta_["reader"] = {{"kind", "video"}, {"frames", count_}, {"fps", fps_}};
}

VideoDataset::~VideoDataset() = default;

Frame VideoDataset::frame(std::size_t i) const {
  if (i >= count_) throw std::out_of_range(fmt::format("frame {} of {} in {}", i, count_, file_.string()));
  std::lock_guard<std::mutex> lock(mu_);
  // Sequential reads are the common case; seek only when the caller jumps.
  if (i != next_) {
    cap_->seek(i);
    next_ = i;
  }
  cv::Mat img;
  if (!cap_->read(img) || img.empty())
    throw InputError(fmt::format("{}: frame {}", file_.string(), i), "a frame that cannot be decoded", "a decodable frame");
  ++next_;
  Frame f;
  f.index = static_cast<std::int64_t>(i);
  f.timestamp = times_[i];
  if (img.channels() == 3) cv::cvtColor(img, f.left, cv::COLOR_BGR2GRAY);
  else if (img.channels() == 4) cv::cvtColor(img, f.left, cv::COLOR_BGRA2GRAY);
  else f.left = img;
  if (!odo_.empty()) f.odometry = odo_[i];
  if (!gt_.empty()) f.ground_truth = planar_pose(gt_[i].x, gt_[i].y, gt_[i].yaw);
  return f;
}

// --------------------------------------------------------------------------------- open_dataset

std::unique_ptr<Dataset> open_dataset(const std::string& path_str) {
  fs::path p(path_str);
  std::error_code ec;
  if (!fs::exists(p, ec)) throw InputError(path_str, "no such file or folder", "a dataset folder or a video file");
  if (fs::is_regular_file(p, ec)) {
    if (is_video_file(p)) return std::make_unique<VideoDataset>(p);
    throw InputError(path_str, "a file that is not a video", "a dataset folder (KITTI or panoramic) or a video file");
  }
  if (fs::is_directory(p / "image_0", ec)) return std::make_unique<KittiDataset>(p);
  if (fs::is_directory(p / "images", ec)) return std::make_unique<PanoramicDataset>(p);
  std::vector<fs::path> videos;
  for (const auto& e : fs::directory_iterator(p, ec))
    if (e.is_regular_file() && is_video_file(e.path())) videos.push_back(e.path());
  if (videos.size() == 1) return std::make_unique<VideoDataset>(videos[0]);
  throw InputError(path_str, videos.empty() ? "no image_0/, no images/ and no video file" : "several video files",
                   "a KITTI folder (image_0/, calib.txt), a panoramic folder (images/, odometry.csv) or one video file");
}

}  // namespace adequa
