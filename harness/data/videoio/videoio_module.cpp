// libadequa_videoio.so: OpenCV's VideoCapture behind adequa::VideoSource (see
// harness/data/video_source.hpp for why this is a module loaded at run time).
#include <opencv2/videoio.hpp>

#include "harness/data/video_source.hpp"

namespace {
class CvVideoSource final : public adequa::VideoSource {
 public:
  explicit CvVideoSource(const char* path) : cap_(path) {}
  bool ok() const { return cap_.isOpened(); }
  double fps() const override { return cap_.get(cv::CAP_PROP_FPS); }
  double frame_count() const override { return cap_.get(cv::CAP_PROP_FRAME_COUNT); }
  bool read(cv::Mat& frame) override { return cap_.read(frame); }
  void seek(std::size_t frame) override { cap_.set(cv::CAP_PROP_POS_FRAMES, double(frame)); }

 private:
  mutable cv::VideoCapture cap_;
};
}  // namespace

extern "C" adequa::VideoSource* adequa_videoio_open(const char* path) {
  auto* s = new CvVideoSource(path);
  if (!s->ok()) {
    delete s;
    return nullptr;
  }
  return s;
}
