#include <embody/recognize/bone_lexicon.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdint>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

namespace embody {
namespace {

// ---- UTF-8 folding -------------------------------------------------------------------------

// Decodes one code point at s[i]; returns 0 and advances by one byte on invalid input.
uint32_t next_code_point(std::string_view s, size_t& i) {
  auto b = static_cast<unsigned char>(s[i]);
  int len = b < 0x80 ? 1 : (b >> 5) == 6 ? 2 : (b >> 4) == 14 ? 3 : (b >> 3) == 30 ? 4 : 0;
  if (len == 0 || i + len > s.size()) {
    ++i;
    return 0;
  }
  uint32_t cp = len == 1 ? b : len == 2 ? (b & 0x1f) : len == 3 ? (b & 0x0f) : (b & 0x07);
  for (int k = 1; k < len; ++k) {
    auto c = static_cast<unsigned char>(s[i + k]);
    if ((c >> 6) != 2) {
      ++i;
      return 0;
    }
    cp = (cp << 6) | (c & 0x3f);
  }
  i += len;
  return cp;
}

void append_utf8(std::string& out, uint32_t cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xc0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3f));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xe0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3f));
    out += static_cast<char>(0x80 | (cp & 0x3f));
  } else {
    out += static_cast<char>(0xf0 | (cp >> 18));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3f));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3f));
    out += static_cast<char>(0x80 | (cp & 0x3f));
  }
}

// Latin-1 and Latin Extended-A letters to their base letter; 0 when not a letter we fold.
char fold_latin(uint32_t cp) {
  static constexpr std::string_view k00c0 = "AAAAAAACEEEEIIIIDNOOOOOxOUUUUYTsaaaaaaaceeeeiiiidnooooo/ouuuuyty";
  if (cp >= 0xc0 && cp <= 0xff) {
    char c = k00c0[cp - 0xc0];
    return (c == 'x' || c == '/') ? 0 : c;
  }
  if (cp >= 0x100 && cp <= 0x17f) {
    static constexpr std::string_view k0100 =
        "AaAaAaCcCcCcCcDdDdEeEeEeEeEeGgGgGgGgHhHhIiIiIiIiIiJjJjKkkLlLlLlLlLlNnNnNnnNnOoOoOoOoRrRrRrSsSsSsSsTtTtTtUuUuUuUuUuUuWwYyYZzZzZzs";
    size_t k = cp - 0x100;
    return k < k0100.size() ? k0100[k] : 0;
  }
  return 0;
}

bool is_cjk(uint32_t cp) { return cp >= 0x2e80; }

// Full-width ASCII to ASCII, accents dropped, separators to spaces; CJK kept as code points.
std::u32string fold(std::string_view name) {
  std::u32string out;
  for (size_t i = 0; i < name.size();) {
    uint32_t cp = next_code_point(name, i);
    if (cp >= 0xff01 && cp <= 0xff5e) cp -= 0xfee0;  // full-width forms
    if (cp == 0x3000 || cp == 0x30fb) cp = ' ';         // ideographic space, katakana middle dot
    if (cp >= 0x80 && !is_cjk(cp)) {
      char c = fold_latin(cp);
      cp = c ? static_cast<uint32_t>(c) : ' ';
    }
    if (cp < 0x80 && !std::isalnum(static_cast<int>(cp))) cp = ' ';
    out += static_cast<char32_t>(cp);
  }
  return out;
}

// ---- word lists ------------------------------------------------------------------------------

// A word list with constant-time lookup (names are checked word by word against every list).
class WordSet {
 public:
  WordSet(std::initializer_list<std::string_view> words) : words_(words), set_(words.begin(), words.end()) {}
  bool has(std::string_view w) const { return set_.count(w) != 0; }
  auto begin() const { return words_.begin(); }
  auto end() const { return words_.end(); }

 private:
  std::vector<std::string_view> words_;
  std::unordered_set<std::string_view> set_;
};



const WordSet kLeft = {"l", "left", "lft", "lt", "izquierdo", "izquierda", "izq", "esquerdo", "esquerda",
                         "esq", "links", "linke", "linker", "gauche", "sx", "sinistro", "\xe5\xb7\xa6"};
const WordSet kRight = {"r", "right", "rgt", "rt", "derecho", "derecha", "der", "direito", "direita",
                          "dir", "rechts", "rechte", "rechter", "droite", "dx", "destro", "\xe5\x8f\xb3"};

// Leading words that tool chains put before every bone name.
const WordSet kPrefixes = {"mixamorig", "def", "org", "j", "bip", "biped", "cc", "base", "valvebiped",
                             "npc", "sk", "rig", "skeleton", "bn", "jnt", "b", "c"};
// Words that carry no meaning of their own anywhere in a name.
const WordSet kNoise = {"armature", "rig", "joint", "jnt", "jt", "bone", "bn", "grp", "group", "node",
                          "object", "obj", "transform", "xform", "sknode", "skeleton", "deform", "geo"};

const WordSet kEnd = {"end", "nub", "tip", "tips", "top", "leaf", "effector", "terminator",
                        "\xe5\x85\x88" /* 先 */};
const WordSet kTwist = {"twist", "roll", "sub", "hojo", "twst", "rotate", "\xe6\x8d\xa9" /* 捩 */,
                          "\xe8\xa3\x9c\xe5\x8a\xa9" /* 補助 */};
const WordSet kHelper = {"helper", "aux", "adj", "corrective", "correct", "adjust", "bicep", "biceps", "tricep",
                           "triceps", "pectoral", "pec", "pecs", "latt", "lat", "lats", "trapezius", "trap",
                           "deltoid", "delt", "quadricep", "quadriceps", "quad", "glute", "gluteus", "scapula",
                           "shoulderblade", "blade", "ulna", "radius", "patella", "kneecap", "muscle",
                           "jiggle", "dyn", "dynamic", "phys", "physics", "spring", "collider", "collision",
                           "volume", "fix", "dummy", "null", "proxy", "offset", "share"};
const WordSet kControl = {"ik", "pole", "target", "goal", "control", "ctrl", "ctl", "controller", "mch",
                            "handle", "locator", "loc", "wgt", "driver", "aim", "constraint", "poletarget"};
const WordSet kSocket = {"socket", "slot", "attach", "attachment", "mount", "holder", "prop", "physgun",
                           "weapon", "gun", "rifle", "pistol", "sword", "shield", "forward", "anim", "grip",
                           "item", "camera", "cam", "light", "bow", "arrow", "staff", "wand"};
const WordSet kAccessory = {"hair", "ponytail", "pony", "braid", "bang", "bangs", "fringe", "skirt", "dress",
                              "tail", "breast", "bust", "boob", "oppai", "cape", "cloak", "coat", "jacket",
                              "cloth", "scarf", "tie", "ribbon", "bag", "hat", "helmet", "hood", "ear", "ears",
                              "wing", "wings", "horn", "horns", "belt", "sleeve", "hem", "tassel", "antenna",
                              "bell", "pouch", "holster", "pad", "acc", "accessory", "earring", "petticoat",
                              "chain", "strap", "apron", "armor", "armour", "sec", "secondary", "robe", "mane", "tentacle", "feather", "sash", "bow",
                              "\xe9\xab\xaa" /* 髪 */, "\xe3\x82\xb9\xe3\x82\xab\xe3\x83\xbc\xe3\x83\x88" /* スカート */,
                              "\xe5\xb0\xbb\xe5\xb0\xbe" /* 尻尾 */, "\xe4\xb9\xb3" /* 乳 */};
const WordSet kFace = {"eye", "eyes", "eyeball", "eyelid", "lid", "brow", "eyebrow", "jaw", "chin", "tongue",
                         "lip", "lips", "teeth", "tooth", "mouth", "nose", "cheek", "face", "facial", "mustache",
                         "beard", "pupil", "iris", "\xe7\x9b\xae" /* 目 */, "\xe7\x9c\xbc" /* 眼 */};
// Palm bones of a finger: the finger a name also gives is the part ("metacarpal_middle").
const WordSet kMetacarpal = {"metacarpal", "metacarpals", "metacarpus", "meta", "carpal", "carpals"};
const WordSet kGeneric = {"bone", "joint", "node", "object", "mesh", "group", "b", "j", "jnt", "null", "empty",
                            "transform", "armature", "dummy", "bn"};

struct PartWord {
  std::string_view word;
  BonePart part;
};

// Whole-word finger names (checked per word so that "spring" or "string" never reads as ring).
constexpr PartWord kFingerWords[] = {
    {"thumb", BonePart::thumb},   {"pulgar", BonePart::thumb},    {"polegar", BonePart::thumb},
    {"daumen", BonePart::thumb},  {"pouce", BonePart::thumb},     {"index", BonePart::index},
    {"pointer", BonePart::index}, {"point", BonePart::index},     {"indice", BonePart::index},
    {"indicador", BonePart::index}, {"zeige", BonePart::index},   {"mid", BonePart::middle},
    {"middle", BonePart::middle}, {"medio", BonePart::middle},    {"mittel", BonePart::middle},
    {"majeur", BonePart::middle}, {"ring", BonePart::ring},       {"anular", BonePart::ring},
    {"annulaire", BonePart::ring}, {"pinky", BonePart::little},   {"pinkie", BonePart::little},
    {"pinkey", BonePart::little}, {"pink", BonePart::little},     {"little", BonePart::little},
    {"menique", BonePart::little}, {"minimo", BonePart::little},  {"mindinho", BonePart::little},
    {"klein", BonePart::little},  {"auriculaire", BonePart::little}, {"finger", BonePart::finger},
    {"fingers", BonePart::finger}, {"dedo", BonePart::finger},    {"digit", BonePart::finger},
    {"fing", BonePart::finger},   {"fngr", BonePart::finger},
    {"\xe8\xa6\xaa\xe6\x8c\x87", BonePart::thumb},                    // 親指
    {"\xe4\xba\xba\xe6\x8c\x87", BonePart::index},                    // 人指
    {"\xe4\xba\xba\xe5\xb7\xae\xe6\x8c\x87", BonePart::index},        // 人差指
    {"\xe4\xb8\xad\xe6\x8c\x87", BonePart::middle},                   // 中指
    {"\xe8\x96\xac\xe6\x8c\x87", BonePart::ring},                     // 薬指
    {"\xe5\xb0\x8f\xe6\x8c\x87", BonePart::little},                   // 小指
};

// Compound patterns searched in the joined words (no separators), most specific first.
constexpr PartWord kCompound[] = {
    {"toebase", BonePart::toes},    {"toes", BonePart::toes},        {"toe", BonePart::toes},
    {"ball", BonePart::toes},       {"zeh", BonePart::toes},         {"ortejo", BonePart::toes},
    {"forearm", BonePart::lower_arm}, {"lowerarm", BonePart::lower_arm}, {"loarm", BonePart::lower_arm},
    {"lowarm", BonePart::lower_arm}, {"elbow", BonePart::lower_arm}, {"antebrazo", BonePart::lower_arm},
    {"antebraco", BonePart::lower_arm}, {"codo", BonePart::lower_arm}, {"cotovelo", BonePart::lower_arm},
    {"unterarm", BonePart::lower_arm}, {"collarbone", BonePart::shoulder}, {"clavicle", BonePart::shoulder},
    {"clavicula", BonePart::shoulder}, {"clav", BonePart::shoulder}, {"collar", BonePart::shoulder},
    {"shoulder", BonePart::shoulder}, {"sholder", BonePart::shoulder}, {"shldr", BonePart::upper_arm},
    {"hombro", BonePart::shoulder}, {"ombro", BonePart::shoulder},  {"schulter", BonePart::shoulder},
    {"upperarm", BonePart::upper_arm}, {"uparm", BonePart::upper_arm}, {"brazo", BonePart::upper_arm},
    {"braco", BonePart::upper_arm}, {"oberarm", BonePart::upper_arm}, {"hand", BonePart::hand},
    {"wrist", BonePart::hand},      {"palm", BonePart::hand},        {"fist", BonePart::hand},
    {"mano", BonePart::hand},       {"muneca", BonePart::hand},      {"pulso", BonePart::hand},
    {"arm", BonePart::upper_arm},   {"ankle", BonePart::foot},       {"tobillo", BonePart::foot},
    {"tornozelo", BonePart::foot},  {"foot", BonePart::foot},        {"feet", BonePart::foot},
    {"fuss", BonePart::foot},       {"calf", BonePart::calf},        {"shin", BonePart::calf},
    {"knee", BonePart::calf},       {"lowerleg", BonePart::calf},    {"loleg", BonePart::calf},
    {"lowleg", BonePart::calf},     {"pantorrilla", BonePart::calf}, {"panturrilha", BonePart::calf},
    {"rodilla", BonePart::calf},    {"joelho", BonePart::calf},      {"canela", BonePart::calf},
    {"unterschenkel", BonePart::calf}, {"thigh", BonePart::thigh},   {"upleg", BonePart::thigh},
    {"upperleg", BonePart::thigh},  {"muslo", BonePart::thigh},      {"coxa", BonePart::thigh},
    {"oberschenkel", BonePart::thigh}, {"leg", BonePart::leg},       {"pierna", BonePart::leg},
    {"perna", BonePart::leg},       {"bein", BonePart::leg},         {"pelvis", BonePart::hips},
    {"pelvic", BonePart::hips},     {"hips", BonePart::hips},        {"hip", BonePart::hips},
    {"cadera", BonePart::hips},     {"quadril", BonePart::hips},     {"bacia", BonePart::hips},
    {"becken", BonePart::hips},     {"neck", BonePart::neck},        {"cuello", BonePart::neck},
    {"pescoco", BonePart::neck},    {"hals", BonePart::neck},        {"head", BonePart::head},
    {"cabeza", BonePart::head},     {"cabeca", BonePart::head},      {"kopf", BonePart::head},
    {"upperchest", BonePart::chest}, {"chest", BonePart::chest},     {"torax", BonePart::chest},
    {"thorax", BonePart::chest},    {"pecho", BonePart::chest},      {"peito", BonePart::chest},
    {"brust", BonePart::chest},     {"ribcage", BonePart::chest},    {"spine", BonePart::spine},
    {"abdomen", BonePart::spine},   {"abdomin", BonePart::spine},    {"torso", BonePart::spine},
    {"waist", BonePart::spine},     {"lowerback", BonePart::spine},  {"back", BonePart::spine},
    {"belly", BonePart::spine},     {"stomach", BonePart::spine},    {"columna", BonePart::spine},
    {"coluna", BonePart::spine},    {"espinha", BonePart::spine},    {"body", BonePart::spine},
    {"ruecken", BonePart::spine},   {"root", BonePart::root},        {"center", BonePart::root},
    {"centre", BonePart::root},     {"master", BonePart::root},      {"cog", BonePart::root},
};

// Japanese (MMD) body words, matched inside a CJK word, longest first.
constexpr PartWord kJapanese[] = {
    {"\xe4\xb8\x8a\xe5\x8d\x8a\xe8\xba\xab" /* 上半身 */, BonePart::spine},
    {"\xe4\xb8\x8b\xe5\x8d\x8a\xe8\xba\xab" /* 下半身 */, BonePart::hips},
    {"\xe3\x82\xbb\xe3\x83\xb3\xe3\x82\xbf\xe3\x83\xbc" /* センター */, BonePart::root},
    {"\xe3\x81\xa4\xe3\x81\xbe\xe5\x85\x88" /* つま先 */, BonePart::toes},
    {"\xe8\xb6\xb3\xe9\xa6\x96" /* 足首 */, BonePart::foot},
    {"\xe6\x89\x8b\xe9\xa6\x96" /* 手首 */, BonePart::hand},
    {"\xe3\x81\xb2\xe3\x81\x98" /* ひじ */, BonePart::lower_arm},
    {"\xe8\x82\x98" /* 肘 */, BonePart::lower_arm},
    {"\xe3\x81\xb2\xe3\x81\x96" /* ひざ */, BonePart::calf},
    {"\xe8\x86\x9d" /* 膝 */, BonePart::calf},
    {"\xe8\x85\x95" /* 腕 */, BonePart::upper_arm},
    {"\xe8\x82\xa9" /* 肩 */, BonePart::shoulder},
    {"\xe9\xa6\x96" /* 首 */, BonePart::neck},
    {"\xe9\xa0\xad" /* 頭 */, BonePart::head},
    {"\xe8\x85\xb0" /* 腰 */, BonePart::hips},
    {"\xe8\xb6\xb3" /* 足 */, BonePart::leg},
    {"\xe6\x89\x8b" /* 手 */, BonePart::hand},
};

bool all_digits(std::string_view w) {
  return !w.empty() && std::all_of(w.begin(), w.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
}

bool looks_hex_id(std::string_view w) {
  if (w.size() < 8) return false;
  int digits = 0;
  for (char c : w) {
    if (!std::isxdigit(static_cast<unsigned char>(c))) return false;
    digits += std::isdigit(static_cast<unsigned char>(c)) ? 1 : 0;
  }
  return digits > 0;
}

bool is_ascii_word(std::string_view w) { return !w.empty() && static_cast<unsigned char>(w[0]) < 0x80; }

// The words a bone word may be glued to after a one-letter side ("lhand", "rthigh", "lcollar").
const WordSet kGluable = {"hand", "arm", "leg", "foot", "thigh", "shin", "calf", "collar", "shoulder",
                            "shldr", "forearm", "uparm", "upleg", "hip", "knee", "elbow", "wrist", "toe",
                            "toes", "clavicle", "finger", "thumb", "index", "mid", "ring", "pinky", "eye"};

// Every word list as one map, word -> the lists it is in (one lookup per word).
enum WordCategory : uint32_t {
  cLeft = 1u << 0, cRight = 1u << 1, cPrefixes = 1u << 2, cNoise = 1u << 3, cEnd = 1u << 4, cTwist = 1u << 5,
  cHelper = 1u << 6, cControl = 1u << 7, cSocket = 1u << 8, cAccessory = 1u << 9, cFace = 1u << 10,
  cGeneric = 1u << 11, cGluable = 1u << 12, cMetacarpal = 1u << 13,
};

uint32_t categories(std::string_view w) {
  static const std::unordered_map<std::string_view, uint32_t> map = [] {
    std::unordered_map<std::string_view, uint32_t> m;
    const std::pair<const WordSet*, uint32_t> lists[] = {
        {&kLeft, cLeft},       {&kRight, cRight},     {&kPrefixes, cPrefixes}, {&kNoise, cNoise},
        {&kEnd, cEnd},         {&kTwist, cTwist},     {&kHelper, cHelper},     {&kControl, cControl},
        {&kSocket, cSocket},   {&kAccessory, cAccessory}, {&kFace, cFace},     {&kGeneric, cGeneric},
        {&kGluable, cGluable}, {&kMetacarpal, cMetacarpal}};
    for (auto [list, bit] : lists)
      for (std::string_view word : *list) m[word] |= bit;
    return m;
  }();
  auto it = map.find(w);
  return it == map.end() ? 0u : it->second;
}

bool in(std::string_view w, uint32_t category) { return (categories(w) & category) != 0; }

}  // namespace

std::vector<std::string> split_bone_name(std::string_view raw) {
  // 1. The last namespace or path component ("mixamorig:Hips", "Armature|Hips").
  std::string_view name = raw;
  if (auto p = name.find_last_of(":|"); p != std::string_view::npos && p + 1 < name.size()) name = name.substr(p + 1);
  std::u32string s = fold(name);

  // 2. Split on separators, camelCase, letter/digit boundaries; CJK runs are words of their own,
  //    with 左/右 split off.
  std::vector<std::string> words;
  std::string cur;
  auto flush = [&] {
    if (!cur.empty()) words.push_back(cur);
    cur.clear();
  };
  for (size_t i = 0; i < s.size(); ++i) {
    char32_t c = s[i];
    if (c == ' ') {
      flush();
      continue;
    }
    if (is_cjk(c)) {
      if (!cur.empty() && is_ascii_word(cur)) flush();
      if (c == 0x5de6 || c == 0x53f3) {  // 左 右
        flush();
        append_utf8(cur, c);
        flush();
        continue;
      }
      append_utf8(cur, c);
      continue;
    }
    if (!cur.empty() && !is_ascii_word(cur)) flush();
    char a = static_cast<char>(c);
    if (!cur.empty()) {
      char prev = cur.back();
      bool prev_digit = std::isdigit(static_cast<unsigned char>(prev));
      bool digit = std::isdigit(static_cast<unsigned char>(a));
      bool upper = std::isupper(static_cast<unsigned char>(a));
      bool prev_lower = std::islower(static_cast<unsigned char>(prev));
      bool prev_upper = std::isupper(static_cast<unsigned char>(prev));
      bool next_lower = i + 1 < s.size() && s[i + 1] < 0x80 && std::islower(static_cast<int>(s[i + 1]));
      if (prev_digit != digit) flush();
      else if (upper && prev_lower) flush();
      else if (upper && prev_upper && next_lower) flush();  // "LHip" -> L Hip, "HIPJoint" -> HIP Joint
    }
    cur += a;
  }
  flush();
  for (auto& w : words)
    if (is_ascii_word(w))
      for (auto& ch : w) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));

  // 3. A side glued to a bone word ("lefthand", "rthigh"), CJK words with a side inside.
  std::vector<std::string> out;
  for (const auto& w : words) {
    bool split = false;
    for (std::string_view side : {"left", "right"}) {
      if (w.size() > side.size() && w.compare(0, side.size(), side) == 0 &&
          !std::isdigit(static_cast<unsigned char>(w[side.size()]))) {
        out.emplace_back(side);
        out.push_back(w.substr(side.size()));
        split = true;
        break;
      }
    }
    if (!split && w.size() > 1 && (w[0] == 'l' || w[0] == 'r') && in(std::string_view(w).substr(1), cGluable)) {
      out.push_back(w.substr(0, 1));
      out.push_back(w.substr(1));
      split = true;
    }
    if (!split) out.push_back(w);
  }
  return out;
}

namespace {

// ---- analyze_bone_name's steps ----------------------------------------------------------------

// 1-2. The words that name the bone: tool-chain prefixes dropped at the front (with their
//      numbers: "Bip01", "mixamorig12"), exporter suffixes at the back (noise words, and numbers
//      after a noise word: "_Armature.001"). At least one word is kept.
std::vector<std::string> core_words(const std::vector<std::string>& words) {
  size_t first = 0;
  while (first < words.size() && words.size() - first > 1 &&
         (in(words[first], cPrefixes) || (first > 0 && all_digits(words[first]) && in(words[first - 1], cPrefixes))))
    ++first;
  size_t last = words.size();
  while (last > first + 1 && (in(words[last - 1], cNoise) ||
                              (all_digits(words[last - 1]) && last >= 2 && in(words[last - 2], cNoise))))
    --last;
  return std::vector<std::string>(words.begin() + static_cast<long>(first), words.begin() + static_cast<long>(last));
}

// The words left once the side words are taken out, with the lists each is in.
struct MeaningfulWords {
  std::vector<std::string> words;
  std::vector<uint32_t> cats;
};

// 3a. Sides on word boundaries only (the first side word says it).
MeaningfulWords take_side(const std::vector<std::string>& kept, NameSide& side) {
  MeaningfulWords m;
  for (const auto& w : kept) {
    const uint32_t c = categories(w);
    if (c & (cLeft | cRight)) {
      if (side == NameSide::none) side = (c & cLeft) ? NameSide::left : NameSide::right;
      continue;
    }
    m.words.push_back(w);
    m.cats.push_back(c);
  }
  return m;
}

// 3b. The role from the words: an end or control word always decides, the others only a bone
//     still free (a body bone). `joined` is the words without numbers and noise, glued together
//     (what the compound patterns are searched in).
BoneRole role_of_words(const MeaningfulWords& m, std::string& joined) {
  BoneRole role = BoneRole::body;
  for (size_t i = 0; i < m.words.size(); ++i) {
    const uint32_t c = m.cats[i];
    const bool free = role == BoneRole::body;
    if (c & cEnd) role = BoneRole::end;
    else if (c & cControl) role = BoneRole::control;
    else if ((c & cTwist) && free) role = BoneRole::twist;
    else if ((c & cHelper) && free) role = BoneRole::helper;
    else if ((c & cSocket) && free) role = BoneRole::socket;
    else if ((c & cAccessory) && free) role = BoneRole::accessory;
    else if ((c & cFace) && free) role = BoneRole::face;
    if (!all_digits(m.words[i]) && !(c & cNoise)) joined += m.words[i];
  }
  return role;
}

// 3c. Roles glued into one word ("handslot", "thightwist", "armHelper" in lower case): body when none.
BoneRole glued_role(const std::string& joined) {
  static constexpr std::pair<std::string_view, BoneRole> kGlued[] = {
      {"socket", BoneRole::socket}, {"slot", BoneRole::socket},   {"attach", BoneRole::socket},
      {"twist", BoneRole::twist},   {"helper", BoneRole::helper}, {"target", BoneRole::control},
      {"pole", BoneRole::control}};
  for (auto [w, r] : kGlued)
    if (joined.find(w) != std::string::npos) return r;
  return BoneRole::body;
}

// 3d. CJK words may carry a role inside ("左腕捩", "頭先"; つま先, the toe tip, is a toe).
void cjk_role(const std::vector<std::string>& words, BoneRole& role) {
  for (const auto& w : words) {
    if (is_ascii_word(w)) continue;
    for (std::string_view t : kTwist)
      if (!is_ascii_word(t) && w.find(t) != std::string::npos) role = BoneRole::twist;
    for (std::string_view a : kAccessory)
      if (!is_ascii_word(a) && w.find(a) != std::string::npos) role = BoneRole::accessory;
    bool toe_tip = w.find("\xe3\x81\xa4\xe3\x81\xbe\xe5\x85\x88") != std::string::npos;  // つま先
    if (!toe_tip && w.size() > 3 && w.compare(w.size() - 3, 3, "\xe5\x85\x88") == 0) role = BoneRole::end;
  }
}

// 4. The part: finger words whole (`part_word` is then that word's index), then compounds in the
//    joined words, then Japanese words; a metacarpal that names no finger is a finger of unknown
//    kind (its place in the hand says which).
BonePart part_of_words(const std::vector<std::string>& words, const std::string& joined, size_t& part_word) {
  part_word = std::string::npos;
  for (size_t i = 0; i < words.size(); ++i)
    for (const auto& fw : kFingerWords)
      if (words[i] == fw.word) {
        part_word = i;
        return fw.part;
      }
  // Short part words only where a word starts: "forehead" and "Forehead_L" are face bones, not
  // the head; a role glued after the part still reads ("handslot", "headtop"); the longer
  // patterns match anywhere ("upperarm", "toebase").
  auto starts_a_word = [&](std::string_view p) {
    return std::any_of(words.begin(), words.end(), [&](const std::string& w) { return w.compare(0, p.size(), p) == 0; });
  };
  for (const auto& cw : kCompound)
    if (cw.word.size() <= 4 ? starts_a_word(cw.word) : joined.find(cw.word) != std::string::npos) return cw.part;
  for (const auto& w : words) {
    if (is_ascii_word(w)) continue;
    for (const auto& jw : kJapanese)
      if (w.find(jw.word) != std::string::npos) return jw.part;
  }
  for (size_t i = 0; i < words.size(); ++i)
    if (in(words[i], cMetacarpal)) {
      part_word = i;
      return BonePart::finger;
    }
  return BonePart::unknown;
}

// 5. The first number after the part word (or anywhere when the part came from a compound); -1.
int number_after(const std::vector<std::string>& words, size_t part_word) {
  for (size_t i = part_word == std::string::npos ? 0 : part_word + 1; i < words.size(); ++i)
    if (all_digits(words[i])) return std::stoi(words[i].substr(0, 6));
  return -1;
}

// 6. Whether a name says anything: more than generic words, numbers and ids, and not a UUID or
//    hash as a whole (it splits into letter/digit bits).
bool informative(const std::vector<std::string>& words, std::string_view raw) {
  bool any = false;
  for (const auto& w : words)
    if (!all_digits(w) && !looks_hex_id(w) && !in(w, cGeneric | cNoise)) any = true;
  std::string compact;  // the whole name as one word
  for (char c : raw)
    if (std::isalnum(static_cast<unsigned char>(c))) compact += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (compact.size() >= 16 && looks_hex_id(compact)) any = false;
  return any;
}

}  // namespace

BoneName analyze_bone_name(std::string_view raw) {
  BoneName out;
  // 1-2. Tool-chain prefixes and exporter suffixes off.
  const std::vector<std::string> kept = core_words(split_bone_name(raw));

  // 3. Sides on word boundaries only; the role from the remaining words, glued words, CJK words.
  MeaningfulWords meaningful = take_side(kept, out.side);
  std::string joined;
  out.role = role_of_words(meaningful, joined);
  if (out.role == BoneRole::body) out.role = glued_role(joined);
  cjk_role(meaningful.words, out.role);

  // 4. The part. A twisting neck or spine bone is the neck or spine itself (CC3 NeckTwist01):
  //    twist helpers belong to limbs. A hip with a side is the bone between pelvis and thigh.
  size_t part_word = std::string::npos;
  out.part = part_of_words(meaningful.words, joined, part_word);
  if (out.role == BoneRole::twist && (out.part == BonePart::neck || out.part == BonePart::spine)) out.role = BoneRole::body;
  if (out.part == BonePart::hips && out.side != NameSide::none) out.part = BonePart::hip_bone;

  // 5. The number; whether it is a metacarpal.
  out.number = number_after(meaningful.words, part_word);
  out.metacarpal = std::any_of(meaningful.words.begin(), meaningful.words.end(),
                               [](const std::string& w) { return in(w, cMetacarpal); });

  // 6. Names that say nothing: only generic words, numbers and ids (and no side).
  out.says_nothing = !informative(meaningful.words, raw) && out.side == NameSide::none;
  if (out.says_nothing) out.part = BonePart::unknown;
  out.words = std::move(meaningful.words);
  return out;
}

std::string_view bone_part_name(BonePart p) {
  static constexpr std::array<std::string_view, 25> kNames = {
      "unknown", "root", "hips", "hip_bone", "spine", "chest", "neck", "head", "shoulder", "upper_arm",
      "lower_arm", "hand", "thigh", "leg", "calf", "foot", "toes", "thumb", "index", "middle", "ring",
      "little", "finger"};
  return kNames[static_cast<size_t>(p)];
}

}  // namespace embody
