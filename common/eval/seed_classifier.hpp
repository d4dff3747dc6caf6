// The seed classifier (common/eval/seed_classifier.cpp: the rules of section 3 and Table 1 of the
// skeleton-recognition paper the project started from, as written), kept as the baseline the
// full classifier is measured against: by the classifier tests and benchmarks and by
// `embody-avatar classify --strategy seed`. The server uses classify(skeleton) (common/recognize/classifier.hpp).
#pragma once

#include <embody/recognize/classifier.hpp>

namespace embody {

enum class Strategy { seed, full };

// `seed`: the paper's rules as written; `full`: classify(skeleton). Never throws.
HumanoidMap classify(const Skeleton& skeleton, Strategy strategy);

}  // namespace embody
