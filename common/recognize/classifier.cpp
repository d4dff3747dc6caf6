#include <embody/recognize/classifier.hpp>

#include <cstdio>

#include <embody/recognize/classifier_internal.hpp>

namespace embody {

HumanoidMap classify(const Skeleton& skeleton) {
  HumanoidMap m = detail::classify_full(skeleton);
  detail::add_file_warnings(skeleton, m);
  return m;
}

namespace detail {

std::string missing_required(const HumanoidMap& m) {
  std::string out;
  for (size_t i = 0; i < kSlotCount; ++i) {
    Slot s = slot_at(i);
    if (is_required(s) && !m.has(s)) {
      if (!out.empty()) out += ", ";
      out += slot_name(s);
    }
  }
  return out;
}

void add_file_warnings(const Skeleton& skeleton, HumanoidMap& m) {
  constexpr size_t kRecommendedBytes = 10u * 1024u * 1024u;
  m.size_bytes = skeleton.size_bytes;
  if (skeleton.size_bytes > kRecommendedBytes) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "file is %.1f MB, over the recommended 10 MB",
                  double(skeleton.size_bytes) / (1024.0 * 1024.0));
    m.warnings.emplace_back(buf);
  }
  if (m.humanoid && m.pose == "other")
    m.warnings.emplace_back("rest pose is not neutral (neither T nor A): bring it into a T or A pose");
}

}  // namespace detail
}  // namespace embody
