#include "engine/space/space_plot.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <fstream>
#include <memory>
#include <stdexcept>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "platform/errors.hpp"
#include "platform/image/image_files.hpp"

namespace handcap::space {

namespace {

struct Rgb {
  int r, g, b;
};

// Colour-blind-safe qualitative palette (Okabe-Ito) for the sample groups.
constexpr std::array<Rgb, 6> kGroupColours = {{{0, 114, 178}, {230, 159, 0}, {0, 158, 115}, {204, 121, 167},
                                               {86, 180, 233}, {213, 94, 0}}};
constexpr Rgb kManifoldColour{60, 60, 60};
constexpr Rgb kBasisColour{200, 20, 20};
constexpr Rgb kInk{20, 20, 20};

struct P2 {
  double x, y;
};

// Drawing primitives shared by the PNG and SVG back ends. Alpha is applied
// per layer: begin_layer/end_layer composite everything drawn in between.
class Canvas {
 public:
  virtual ~Canvas() = default;
  virtual void begin_layer(double alpha) = 0;
  virtual void end_layer() = 0;
  virtual void line(P2 a, P2 b, Rgb c, double width) = 0;
  virtual void dot(P2 p, double radius, Rgb c) = 0;
  virtual void ring(P2 p, double radius, Rgb c, double width) = 0;
  virtual void rect(P2 a, P2 b, Rgb c) = 0;
  virtual void text(P2 p, const std::string& s, double size, Rgb c) = 0;
  virtual double text_width(const std::string& s, double size) const = 0;
  virtual void save(const std::string& path) = 0;
};

class PngCanvas final : public Canvas {
 public:
  PngCanvas(int w, int h) : image_(h, w, CV_8UC3, cv::Scalar(255, 255, 255)) {}
  void begin_layer(double alpha) override {
    alpha_ = alpha;
    layer_ = cv::Mat(image_.size(), CV_8UC3, cv::Scalar(0, 0, 0));
    mask_ = cv::Mat(image_.size(), CV_8UC1, cv::Scalar(0));
    in_layer_ = true;
  }
  void end_layer() override {
    cv::Mat blended;
    cv::addWeighted(layer_, alpha_, image_, 1.0 - alpha_, 0.0, blended);
    blended.copyTo(image_, mask_);
    in_layer_ = false;
  }
  void line(P2 a, P2 b, Rgb c, double width) override {
    draw([&](cv::Mat& m, const cv::Scalar& s) { cv::line(m, pt(a), pt(b), s, std::max(1, static_cast<int>(std::lround(width))), lt()); }, c);
  }
  void dot(P2 p, double radius, Rgb c) override {
    draw([&](cv::Mat& m, const cv::Scalar& s) { cv::circle(m, pt(p), std::max(1, static_cast<int>(std::lround(radius))), s, cv::FILLED, lt()); }, c);
  }
  void ring(P2 p, double radius, Rgb c, double width) override {
    draw([&](cv::Mat& m, const cv::Scalar& s) { cv::circle(m, pt(p), static_cast<int>(std::lround(radius)), s, std::max(1, static_cast<int>(std::lround(width))), lt()); }, c);
  }
  void rect(P2 a, P2 b, Rgb c) override {
    draw([&](cv::Mat& m, const cv::Scalar& s) { cv::rectangle(m, pt(a), pt(b), s, 1, cv::LINE_8); }, c);
  }
  void text(P2 p, const std::string& s, double size, Rgb c) override {
    const double scale = size / 22.0;  // Hershey simplex is ~22 px tall at scale 1
    draw([&](cv::Mat& m, const cv::Scalar& col) { cv::putText(m, s, pt(p), cv::FONT_HERSHEY_SIMPLEX, scale, col, 1, lt()); }, c);
  }
  double text_width(const std::string& s, double size) const override {
    int baseline = 0;
    return cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, size / 22.0, 1, &baseline).width;
  }
  void save(const std::string& path) override {
    platform::image::PngWriteOptions png;
    png.compression_level = 9;
    platform::image::write_png_file(path, image_, png);
  }

 private:
  // Layers are composited through a binary mask, so their primitives are drawn
  // without anti-aliasing (blended edges would darken against the empty layer).
  int lt() const { return in_layer_ ? cv::LINE_8 : cv::LINE_AA; }
  static cv::Point pt(P2 p) { return {static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y))}; }
  template <typename Fn>
  void draw(Fn&& fn, Rgb c) {
    const cv::Scalar s(c.b, c.g, c.r);
    if (in_layer_) {
      fn(layer_, s);
      fn(mask_, cv::Scalar(255));
    } else {
      fn(image_, s);
    }
  }
  cv::Mat image_, layer_, mask_;
  double alpha_ = 1.0;
  bool in_layer_ = false;
};

class SvgCanvas final : public Canvas {
 public:
  SvgCanvas(int w, int h) {
    out_ = fmt::format("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" "
                       "font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
                       w, h, w, h);
  }
  void begin_layer(double alpha) override { out_ += fmt::format("<g opacity=\"{:.2f}\">\n", alpha); }
  void end_layer() override { out_ += "</g>\n"; }
  void line(P2 a, P2 b, Rgb c, double width) override {
    out_ += fmt::format("<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"{}\" stroke-width=\"{:.1f}\"/>\n",
                        a.x, a.y, b.x, b.y, colour(c), width);
  }
  void dot(P2 p, double radius, Rgb c) override {
    out_ += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"{:.1f}\" fill=\"{}\"/>\n", p.x, p.y, radius, colour(c));
  }
  void ring(P2 p, double radius, Rgb c, double width) override {
    out_ += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"{:.1f}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{:.1f}\"/>\n",
                        p.x, p.y, radius, colour(c), width);
  }
  void rect(P2 a, P2 b, Rgb c) override {
    out_ += fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"none\" stroke=\"{}\"/>\n",
                        std::min(a.x, b.x), std::min(a.y, b.y), std::abs(b.x - a.x), std::abs(b.y - a.y), colour(c));
  }
  void text(P2 p, const std::string& s, double size, Rgb c) override {
    std::string escaped;
    for (const char ch : s) {
      if (ch == '<') escaped += "&lt;";
      else if (ch == '>') escaped += "&gt;";
      else if (ch == '&') escaped += "&amp;";
      else escaped += ch;
    }
    out_ += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"{:.1f}\" fill=\"{}\">{}</text>\n", p.x, p.y, size,
                        colour(c), escaped);
  }
  double text_width(const std::string& s, double size) const override {
    return 0.55 * size * static_cast<double>(s.size());  // sans-serif average advance
  }
  void save(const std::string& path) override {
    std::ofstream f(path, std::ios::binary);
    if (!f) throw OutputError(path + ": cannot open for writing");
    f << out_ << "</svg>\n";
    if (!f.flush()) throw OutputError(path + ": write failed");
  }

 private:
  static std::string colour(Rgb c) { return fmt::format("#{:02x}{:02x}{:02x}", c.r, c.g, c.b); }
  std::string out_;
};

bool has_extension(const std::string& path, const char* ext) {
  std::string lower = path;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  const std::string e(ext);
  return lower.size() >= e.size() && lower.compare(lower.size() - e.size(), e.size(), e) == 0;
}

// One panel: axes (ax, ay) of the space mapped into a pixel rectangle.
struct Panel {
  int ax, ay;
  double left, top, width, height;
  double x0, x1, y0, y1;  // data range
  P2 map(const ConfigVector& v) const {
    return {left + (v[ax] - x0) / (x1 - x0) * width, top + (1.0 - (v[ay] - y0) / (y1 - y0)) * height};
  }
};

}  // namespace

void write_space_plot(const std::string& path, const ConfigurationSpace& space, const SpacePlotData& data,
                      const SpacePlotOptions& options) {
  std::unique_ptr<Canvas> canvas;
  if (has_extension(path, ".png")) canvas = std::make_unique<PngCanvas>(options.width, options.height);
  else if (has_extension(path, ".svg")) canvas = std::make_unique<SvgCanvas>(options.width, options.height);
  else throw std::invalid_argument(path + ": the plot must be a .png or .svg file");

  const int dim = space.dim();
  std::vector<std::pair<int, int>> views = {{0, dim > 1 ? 1 : 0}};
  if (dim >= 3) views.emplace_back(0, 2);
  const double total_variance = space.variance_kept() > 0.0 ? space.variances().sum() / space.variance_kept() : 1.0;

  const double margin_l = 60, margin_r = 20, margin_t = 50, margin_b = 80, gap = 60;
  const double panel_w = (options.width - margin_l - margin_r - gap * static_cast<double>(views.size() - 1)) /
                         static_cast<double>(views.size());
  const double panel_h = options.height - margin_t - margin_b;
  std::vector<Panel> panels;
  for (size_t v = 0; v < views.size(); ++v) {
    Panel p{views[v].first, views[v].second, margin_l + static_cast<double>(v) * (panel_w + gap), margin_t, panel_w,
            panel_h, 0, 0, 0, 0};
    // Range: the basis states and the 0.5-99.5% of the samples, plus 6%.
    std::vector<double> xs, ys;
    for (const auto& x : data.points) {
      xs.push_back(x[p.ax]);
      ys.push_back(x[p.ay]);
    }
    double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
    if (!xs.empty()) {
      std::sort(xs.begin(), xs.end());
      std::sort(ys.begin(), ys.end());
      const size_t lo = xs.size() / 200, hi = xs.size() - 1 - xs.size() / 200;
      x0 = xs[lo], x1 = xs[hi], y0 = ys[lo], y1 = ys[hi];
    }
    for (const auto& b : space.basis()) {
      x0 = std::min(x0, b.x[p.ax]), x1 = std::max(x1, b.x[p.ax]);
      y0 = std::min(y0, b.x[p.ay]), y1 = std::max(y1, b.x[p.ay]);
    }
    const double px = 0.06 * std::max(1e-9, x1 - x0), py = 0.06 * std::max(1e-9, y1 - y0);
    p.x0 = x0 - px, p.x1 = x1 + px, p.y0 = y0 - py, p.y1 = y1 + py;
    panels.push_back(p);
  }

  canvas->text({margin_l, 22}, data.title, 15, kInk);
  for (const Panel& p : panels) {
    auto inside = [&](P2 q) { return q.x >= p.left && q.x <= p.left + p.width && q.y >= p.top && q.y <= p.top + p.height; };
    canvas->rect({p.left, p.top}, {p.left + p.width, p.top + p.height}, kInk);
    const auto pct = [&](int axis) { return 100.0 * space.variances()[axis] / total_variance; };
    const std::string xlabel = fmt::format("horizontal: PC{} ({:.1f}% of the variance)", p.ax + 1, pct(p.ax));
    canvas->text({p.left + (p.width - canvas->text_width(xlabel, 13)) / 2, p.top + p.height + 20}, xlabel, 13, kInk);
    canvas->text({p.left, p.top - 7}, fmt::format("vertical: PC{} ({:.1f}%)", p.ay + 1, pct(p.ay)), 13, kInk);

    canvas->begin_layer(0.7);
    for (size_t k = 0; k < data.points.size(); ++k) {
      const P2 q = p.map(data.points[k]);
      if (!inside(q)) continue;
      const int g = k < data.group.size() ? data.group[k] : 0;
      canvas->dot(q, 1.0, kGroupColours[static_cast<size_t>(g) % kGroupColours.size()]);
    }
    canvas->end_layer();

    canvas->begin_layer(0.25);
    for (const auto& [i, j] : space.manifolds())
      canvas->line(p.map(space.basis()[static_cast<size_t>(i)].x), p.map(space.basis()[static_cast<size_t>(j)].x), kManifoldColour, 1.0);
    canvas->end_layer();

    for (const auto& b : space.basis()) {
      const P2 q = p.map(b.x);
      canvas->dot(q, 4.0, kBasisColour);
      canvas->ring(q, 4.0, kInk, 1.0);
    }
    for (const auto& b : space.basis()) {
      const P2 q = p.map(b.x);
      canvas->text({q.x + 5, q.y - 4}, b.name, 9, kInk);
    }
  }

  // Legend, laid out with the measured text widths.
  double lx = margin_l;
  const double ly = options.height - 24;
  auto entry = [&](const std::string& label) {
    canvas->text({lx + 14, ly}, label, 13, kInk);
    lx += 14 + canvas->text_width(label, 13) + 28;
  };
  for (size_t g = 0; g < data.group_names.size(); ++g) {
    canvas->dot({lx + 5, ly - 4}, 4, kGroupColours[g % kGroupColours.size()]);
    entry(data.group_names[g]);
  }
  canvas->dot({lx + 5, ly - 4}, 4, kBasisColour);
  entry("basis state (thumb..little, initial = curled)");
  canvas->line({lx - 6, ly - 4}, {lx + 10, ly - 4}, kManifoldColour, 1.0);
  entry("manifold L_ij");
  canvas->save(path);
}

}  // namespace handcap::space
