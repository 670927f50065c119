#pragma once
// "Did you mean ...?" for names a user types: subcommands, options, plugin,
// pipeline and preset names. The valid names are always known where the
// error is raised, so the nearest one is cheap to offer and saves the user a
// trip to --help for a one-letter typo.

#include <string>
#include <vector>

namespace firebot {

// Edits (insert, delete, substitute, swap two neighbours) that turn `a`
// into `b` (optimal string alignment distance). A swap counts as one edit
// because "trian" for "train" is as common a typo as a missing letter.
std::size_t edit_distance(const std::string& a, const std::string& b);

// The candidate nearest to `word` when it is near enough to be a typo
// (at most 2 edits, or a third of the word's length for long words), else
// "". Ties go to the first candidate, so the caller's order decides.
std::string nearest_name(const std::string& word, const std::vector<std::string>& candidates);

// " (did you mean 'X'?)" for the nearest candidate, else "": ready to
// append to an error message that already names `word`.
std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace firebot
