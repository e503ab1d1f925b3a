#include "caustic/postproc/post_options.h"

namespace caustic::postproc {

planner::Box3 envelopeInWorkFrame(const planner::Machine& m, const planner::Stock& s) {
    const double ox = s.table_x_mm, oy = s.table_y_mm, oz = s.table_z_mm + s.thickness_mm;
    planner::Box3 box;
    box.lo = {-ox, -oy, -oz};
    box.hi = {m.envelope_x_mm - ox, m.envelope_y_mm - oy, m.envelope_z_mm - oz};
    box.empty = false;
    return box;
}

}  // namespace caustic::postproc
