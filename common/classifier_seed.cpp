// The `seed` strategy: the paper's rules as written (section 3, Table 1). Placeholder.
#include "classifier_internal.hpp"

namespace embody::detail {

HumanoidMap classify_seed(const Skeleton&) {
  HumanoidMap m;
  m.strategy = "seed";
  m.reason = "seed strategy not implemented yet";
  return m;
}

}  // namespace embody::detail
