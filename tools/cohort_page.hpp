// STUDY/report.html: the cohort page of a study, from its database.
#pragma once

#include <filesystem>

#include "study_db.hpp"

namespace bcg::tools {

/// Writes `dir`/report.html (whole or not at all) from the study in `db`:
/// every recording, and per subject the trends of its templates' features
/// and its grand-average template; links each recording's report under
/// `dir`/reports/ when there is one.
void write_cohort_page(const std::filesystem::path& dir, const StudyDatabase& db);

}  // namespace bcg::tools
