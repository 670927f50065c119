#pragma once
// What `firebot loops` writes into its output folder:
//   loops.json      schema "firebot.loops/1": settings, vocabulary header,
//                   pipeline, the candidates over the threshold (thesis table
//                   15 with ground-truth columns), every query's best match,
//                   the summary, the precision-recall curve
//   loops.md        the candidates table and the summary
//   similarity.png  the similarity matrix as a heatmap (fig. 5.20), the
//                   accepted candidates outlined

#include <filesystem>
#include <string>

#include "places/loop_benchmark.h"

namespace firebot::places {

// The JSON record of one run.
Json loops_json(const LoopBenchmarkResult& result, const LoopBenchmarkOptions& options, const Vocabulary& vocabulary,
                const Json& pipeline_json, const std::string& pipeline_source);

// The Markdown summary and table.
std::string loops_markdown(const LoopBenchmarkResult& result, const LoopBenchmarkOptions& options,
                           const Vocabulary& vocabulary);

// Writes the three files into `out` (created); DataError naming a file that
// cannot be written.
void write_loop_outputs(const std::filesystem::path& out, const LoopBenchmarkResult& result,
                        const LoopBenchmarkOptions& options, const Vocabulary& vocabulary, const Json& pipeline_json,
                        const std::string& pipeline_source);

}  // namespace firebot::places
