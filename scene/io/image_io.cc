#include "scene/io/image_io.h"

#include <vector>

#include <glog/logging.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/sha256.h"
#include "common/status.h"
#include "scene/image_header.h"

namespace ibr {
namespace fs = std::filesystem;

absl::StatusOr<std::string> EncodeImage(const cv::Mat& bgr, ImageEncoding encoding,
                                        PngEffort effort) {
  CHECK_EQ(bgr.type(), CV_8UC3);
  std::vector<uchar> buffer;
  std::vector<int> params;
  const char* ext = ".png";
  if (encoding == ImageEncoding::kJpeg) {
    ext = ".jpg";
    params = {cv::IMWRITE_JPEG_QUALITY, 95};
  } else {
    params = {cv::IMWRITE_PNG_COMPRESSION, effort == PngEffort::kFast ? 1 : 6};
  }
  if (!cv::imencode(ext, bgr, buffer, params)) {
    return absl::InternalError(absl::StrCat("cannot encode image as ", ext));
  }
  return std::string(buffer.begin(), buffer.end());
}

absl::StatusOr<cv::Mat> DecodeImage(absl::string_view bytes, absl::string_view source,
                                    DecodedChannels channels) {
  absl::StatusOr<ImageHeader> header = ReadImageHeader(bytes);
  if (!header.ok()) return Annotate(header.status(), source);
  if (int64_t{header->width} * header->height > kMaxImagePixels) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %dx%d pixels, more than the %d that ibr decodes", source,
                        header->width, header->height, kMaxImagePixels));
  }
  cv::Mat image;
  try {
    const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
    image = cv::imdecode(
        raw, channels == DecodedChannels::kBgr ? cv::IMREAD_COLOR : cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return absl::DataLossError(absl::StrCat(source, ": cannot decode: ", e.what()));
  }
  if (image.empty()) {
    return absl::DataLossError(absl::StrCat(source, ": cannot decode as PNG or JPEG"));
  }
  return image;
}

absl::StatusOr<cv::Mat> LoadImage(const Scene& scene, const ReferenceImage& image) {
  IBR_ASSIGN_OR_RETURN(std::string bytes, ReadImageFile(scene, image));
  return DecodeImage(bytes, scene.ImagePath(image).string());
}

absl::Status WriteReferenceImage(const fs::path& images_dir, const cv::Mat& bgr,
                                 ReferenceImage& image) {
  IBR_RETURN_IF_ERROR(Annotate(ValidateImageName(image.name), "image name '" + image.name + "'"));
  image.encoding = EncodingFromName(image.name);
  IBR_ASSIGN_OR_RETURN(std::string bytes, EncodeImage(bgr, image.encoding));
  const fs::path path = images_dir / image.name;
  IBR_RETURN_IF_ERROR(CreateDirectories(path.parent_path()));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(path, bytes));
  image.byte_size = bytes.size();
  image.sha256 = Sha256Hex(bytes);
  return absl::OkStatus();
}

}  // namespace ibr
