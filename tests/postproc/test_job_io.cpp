#include <gtest/gtest.h>

#include <string>

#include "caustic/core/util/error.h"
#include "caustic/postproc/job_io.h"

namespace caustic::postproc {
namespace {

Job twoTools() {
    Job job;
    job.language = Language::Gcode;
    job.machine = "grbl-router";
    job.touch_off_mm = {1.25, 2.5, 0.0};
    job.programs = {{"job.1.nc", "flat 3.175 mm", {"rough"}, 1000, 0.1 + 0.2},
                    {"job.2.nc", "engraver 0.13 mm", {"rest", "fine"}, 2000, 1.0 / 3.0}};
    job.estimated_s = job.programs[0].estimated_s + job.programs[1].estimated_s;
    return job;
}

TEST(JobSidecar, TextReadsBackToTheSameJob) {
    const Job job = twoTools();
    const Job back = parseJobFile(jobFileText(job), "job");
    EXPECT_EQ(back.language, job.language);
    EXPECT_EQ(back.machine, job.machine);
    EXPECT_EQ(back.touch_off_mm.x_mm, job.touch_off_mm.x_mm);
    EXPECT_EQ(back.touch_off_mm.y_mm, job.touch_off_mm.y_mm);
    EXPECT_EQ(back.estimated_s, job.estimated_s);
    ASSERT_EQ(back.programs.size(), 2u);
    EXPECT_EQ(back.programs[1].file, "job.2.nc");
    EXPECT_EQ(back.programs[1].passes, job.programs[1].passes);
    EXPECT_EQ(back.programs[1].estimated_s, job.programs[1].estimated_s);
}

// JSON reads 1e999 as infinity: a time the job never takes, refused like any bad field.
TEST(JobSidecar, RefusesTimesThatAreNotFiniteOrNegative) {
    const std::string text = jobFileText(twoTools());
    const std::string one = "\"estimated_s\": 0.3333333333333333";
    ASSERT_NE(text.find(one), std::string::npos);
    for (const char* bad : {"1e999", "-1e999", "-2.0"}) {
        std::string field = "\"estimated_s\": ";
        field += bad;
        std::string t = text;
        t.replace(t.find(one), one.size(), field);
        EXPECT_THROW(parseJobFile(t, "job"), InputError) << bad;
    }
}

}  // namespace
}  // namespace caustic::postproc
