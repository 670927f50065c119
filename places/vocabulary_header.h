#pragma once
// The header of a vocabulary (its VocabularyInfo and size) as JSON, for the
// records of `firebot vocab train` and `firebot loops` and for `firebot
// vocab info`.

#include "core/params.h"
#include "places/vocabulary.h"

namespace firebot::places {

Json vocabulary_header(const Vocabulary& vocabulary);

}  // namespace firebot::places
