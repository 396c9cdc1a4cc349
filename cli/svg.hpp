// A small SVG writer for lanecast's pictures: scenes, tracks, and report charts.
#pragma once

#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace lanecast::cli {

class Svg {
 public:
  Svg(double width, double height);
  void rect(double x, double y, double w, double h, const std::string& fill,
            const std::string& stroke = "none", double stroke_width = 0.0, double opacity = 1.0);
  void line(double x1, double y1, double x2, double y2, const std::string& stroke, double width,
            const std::string& dash = "");
  void polyline(const std::vector<std::pair<double, double>>& points, const std::string& stroke,
                double width);
  void arrow(double x1, double y1, double x2, double y2, const std::string& stroke, double width);
  void circle(double cx, double cy, double r, const std::string& fill);
  void text(double x, double y, const std::string& s, double size, const std::string& fill = "#222",
            const std::string& anchor = "start");
  std::string str() const;

 private:
  double width_;
  double height_;
  std::string body_;
};

// Escapes &, <, > and quotes for SVG text.
std::string svg_escape(const std::string& s);

// A line chart: named series of (x, y) points, axes with ticks, a legend.
struct ChartSeries {
  std::string name;
  std::string colour;
  std::vector<std::pair<double, double>> points;
};
struct ChartOptions {
  std::string title;
  std::string x_label;
  std::string y_label;
  double width = 720;
  double height = 420;
  // Fixed ranges (NaN: from the data).
  double x_min = std::numeric_limits<double>::quiet_NaN();
  double x_max = std::numeric_limits<double>::quiet_NaN();
  double y_min = std::numeric_limits<double>::quiet_NaN();
  double y_max = std::numeric_limits<double>::quiet_NaN();
  // Horizontal reference lines (y, label).
  std::vector<std::pair<double, std::string>> reference_lines;
};
std::string line_chart(const std::vector<ChartSeries>& series, const ChartOptions& options);

}  // namespace lanecast::cli
