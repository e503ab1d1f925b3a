#include "caustic/planner/stock.h"

#include <cmath>

#include "caustic/core/util/error.h"
#include "caustic/planner/machine.h"

namespace caustic::planner {

void validate(const Stock& s, const Machine& m, const std::string& what) {
    auto positive = [&](const char* key, double v) {
        if (!(v > 0.0) || !std::isfinite(v))
            throw InputError(what + ": stock." + key + " must be > 0, got " + std::to_string(v));
    };
    auto nonNegative = [&](const char* key, double v) {
        if (!(v >= 0.0) || !std::isfinite(v))
            throw InputError(what + ": stock." + key + " must be >= 0, got " + std::to_string(v));
    };
    positive("size_x_mm", s.size_x_mm);
    positive("size_y_mm", s.size_y_mm);
    positive("thickness_mm", s.thickness_mm);
    nonNegative("table_x_mm", s.table_x_mm);
    nonNegative("table_y_mm", s.table_y_mm);
    nonNegative("table_z_mm", s.table_z_mm);
    if (s.table_x_mm + s.size_x_mm > m.envelope_x_mm || s.table_y_mm + s.size_y_mm > m.envelope_y_mm)
        throw InputError(what + ": the stock (" + std::to_string(s.size_x_mm) + " x " + std::to_string(s.size_y_mm) +
                         " mm at " + std::to_string(s.table_x_mm) + ", " + std::to_string(s.table_y_mm) +
                         ") leaves the envelope of " + m.name);
    if (s.table_z_mm + s.thickness_mm + m.safe_z_mm > m.envelope_z_mm)
        throw InputError(what + ": the stock's top (" + std::to_string(s.table_z_mm + s.thickness_mm) +
                         " mm) plus the safe height " + std::to_string(m.safe_z_mm) + " mm exceeds the Z travel of " +
                         std::to_string(m.envelope_z_mm) + " mm");
}

}  // namespace caustic::planner
