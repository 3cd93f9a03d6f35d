#pragma once
// Video decoding behind a small interface, loaded at run time from the module
// libadequa_videoio.so (OpenCV videoio). Keeping videoio out of the `adequa` binary matters:
// videoio pulls in libavcodec -> libjxl -> libhwy, whose start-up code executes RDTSCP, an
// instruction valgrind 3.19 does not emulate on every CPU — with it linked in, `adequa profile`
// could not run the command under callgrind at all.
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace adequa {

class VideoSource {
 public:
  virtual ~VideoSource() = default;
  virtual double fps() const = 0;
  virtual double frame_count() const = 0;  // <= 0 when the container does not say
  virtual bool read(cv::Mat& frame) = 0;
  virtual void seek(std::size_t frame) = 0;
};

// Opens a video with the videoio module; nullptr when the file cannot be opened. InputError when
// the module itself is missing (it is built with adequa, next to the binary).
std::unique_ptr<VideoSource> open_video_source(const std::filesystem::path& file);

}  // namespace adequa

// The module's entry point.
extern "C" adequa::VideoSource* adequa_videoio_open(const char* path);
