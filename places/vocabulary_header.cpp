#include "places/vocabulary_header.h"

namespace firebot::places {

Json vocabulary_header(const Vocabulary& vocabulary) {
  const VocabularyInfo& i = vocabulary.info();
  return {{"descriptor_type", i.descriptor_type},
          {"descriptor_cols", i.descriptor_cols},
          {"descriptor_cv_type", i.descriptor_cv_type == CV_8U ? "CV_8U" : "CV_32F"},
          {"norm", to_string(i.norm)},
          {"pipeline_name", i.pipeline_name},
          {"pipeline_hash", i.pipeline_hash},
          {"branching", i.branching},
          {"levels", i.levels},
          {"scoring", to_string(i.scoring)},
          {"words", vocabulary.words()},
          {"nodes", vocabulary.nodes()},
          {"training_images", i.training_images},
          {"training_descriptors", i.training_descriptors}};
}

}  // namespace firebot::places
