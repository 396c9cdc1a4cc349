#include "cli/svg.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace lanecast::cli {

namespace {
std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}
}  // namespace

std::string svg_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

Svg::Svg(double width, double height) : width_(width), height_(height) {}

void Svg::rect(double x, double y, double w, double h, const std::string& fill,
               const std::string& stroke, double stroke_width, double opacity) {
  body_ += "<rect x=\"" + num(x) + "\" y=\"" + num(y) + "\" width=\"" + num(w) + "\" height=\"" +
           num(h) + "\" fill=\"" + fill + "\" stroke=\"" + stroke + "\" stroke-width=\"" +
           num(stroke_width) + "\" opacity=\"" + num(opacity) + "\"/>\n";
}

void Svg::line(double x1, double y1, double x2, double y2, const std::string& stroke, double width,
               const std::string& dash) {
  body_ += "<line x1=\"" + num(x1) + "\" y1=\"" + num(y1) + "\" x2=\"" + num(x2) + "\" y2=\"" +
           num(y2) + "\" stroke=\"" + stroke + "\" stroke-width=\"" + num(width) + "\"" +
           (dash.empty() ? "" : " stroke-dasharray=\"" + dash + "\"") + "/>\n";
}

void Svg::polyline(const std::vector<std::pair<double, double>>& points, const std::string& stroke,
                   double width) {
  if (points.empty()) return;
  body_ += "<polyline fill=\"none\" stroke=\"" + stroke + "\" stroke-width=\"" + num(width) +
           "\" points=\"";
  for (const auto& [x, y] : points) body_ += num(x) + "," + num(y) + " ";
  body_ += "\"/>\n";
}

void Svg::arrow(double x1, double y1, double x2, double y2, const std::string& stroke,
                double width) {
  line(x1, y1, x2, y2, stroke, width);
  const double angle = std::atan2(y2 - y1, x2 - x1);
  const double head = 3.0 + 2.0 * width;
  for (double side : {-0.45, 0.45}) {
    line(x2, y2, x2 - head * std::cos(angle + side), y2 - head * std::sin(angle + side), stroke,
         width);
  }
}

void Svg::circle(double cx, double cy, double r, const std::string& fill) {
  body_ += "<circle cx=\"" + num(cx) + "\" cy=\"" + num(cy) + "\" r=\"" + num(r) + "\" fill=\"" +
           fill + "\"/>\n";
}

void Svg::text(double x, double y, const std::string& s, double size, const std::string& fill,
               const std::string& anchor) {
  body_ += "<text x=\"" + num(x) + "\" y=\"" + num(y) +
           "\" font-family=\"sans-serif\" font-size=\"" + num(size) + "\" fill=\"" + fill +
           "\" text-anchor=\"" + anchor + "\">" + svg_escape(s) + "</text>\n";
}

std::string Svg::str() const {
  return "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(width_) + "\" height=\"" +
         num(height_) + "\" viewBox=\"0 0 " + num(width_) + " " + num(height_) + "\">\n" +
         "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n" + body_ + "</svg>\n";
}

std::string line_chart(const std::vector<ChartSeries>& series, const ChartOptions& o) {
  double x_lo = o.x_min;
  double x_hi = o.x_max;
  double y_lo = o.y_min;
  double y_hi = o.y_max;
  double dx_lo = 1e300, dx_hi = -1e300, dy_lo = 1e300, dy_hi = -1e300;
  for (const ChartSeries& s : series) {
    for (const auto& [x, y] : s.points) {
      if (!std::isfinite(x) || !std::isfinite(y)) continue;
      dx_lo = std::min(dx_lo, x);
      dx_hi = std::max(dx_hi, x);
      dy_lo = std::min(dy_lo, y);
      dy_hi = std::max(dy_hi, y);
    }
  }
  for (const auto& [y, label] : o.reference_lines) {
    dy_lo = std::min(dy_lo, y);
    dy_hi = std::max(dy_hi, y);
  }
  if (std::isnan(x_lo)) x_lo = dx_lo;
  if (std::isnan(x_hi)) x_hi = dx_hi;
  if (std::isnan(y_lo)) y_lo = dy_lo;
  if (std::isnan(y_hi)) y_hi = dy_hi;
  if (!(x_hi > x_lo)) x_hi = x_lo + 1.0;
  if (!(y_hi > y_lo)) y_hi = y_lo + 1.0;
  std::size_t longest = 0;
  for (const ChartSeries& s : series) longest = std::max(longest, s.name.size());
  const double left = 70, top = 40, bottom = 55;
  const double right = 60.0 + 6.3 * static_cast<double>(longest);  // room for the legend
  const double width = std::max(o.width, left + right + 400.0);
  const double pw = width - left - right;
  const double ph = o.height - top - bottom;
  auto px = [&](double x) { return left + (x - x_lo) / (x_hi - x_lo) * pw; };
  auto py = [&](double y) { return top + ph - (y - y_lo) / (y_hi - y_lo) * ph; };
  Svg svg(width, o.height);
  svg.text(width / 2, 24, o.title, 15, "#111", "middle");
  svg.rect(left, top, pw, ph, "none", "#888", 1);
  for (int i = 0; i <= 5; ++i) {
    const double x = x_lo + (x_hi - x_lo) * i / 5.0;
    const double y = y_lo + (y_hi - y_lo) * i / 5.0;
    svg.line(px(x), top + ph, px(x), top + ph + 5, "#888", 1);
    svg.text(px(x), top + ph + 18, num(x), 11, "#444", "middle");
    svg.line(left - 5, py(y), left, py(y), "#888", 1);
    svg.line(left, py(y), left + pw, py(y), "#eee", 1);
    svg.text(left - 8, py(y) + 4, num(y), 11, "#444", "end");
  }
  svg.text(left + pw / 2, o.height - 12, o.x_label, 12, "#222", "middle");
  svg.text(left, top - 8, o.y_label, 12, "#222", "start");
  for (const auto& [y, label] : o.reference_lines) {
    svg.line(left, py(y), left + pw, py(y), "#999", 1, "6,4");
    svg.text(left + pw - 4, py(y) - 4, label, 10, "#666", "end");
  }
  double legend_y = top + 10;
  for (const ChartSeries& s : series) {
    std::vector<std::pair<double, double>> pts;
    for (const auto& [x, y] : s.points) {
      if (std::isfinite(x) && std::isfinite(y)) pts.emplace_back(px(x), py(y));
    }
    svg.polyline(pts, s.colour, 2);
    for (const auto& [x, y] : pts) svg.circle(x, y, 2.5, s.colour);
    svg.line(left + pw + 15, legend_y, left + pw + 35, legend_y, s.colour, 3);
    svg.text(left + pw + 40, legend_y + 4, s.name, 11);
    legend_y += 18;
  }
  return svg.str();
}

}  // namespace lanecast::cli
