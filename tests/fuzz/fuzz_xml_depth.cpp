// Fuzz target: the XML depth guard (checkXmlDepth) in front of the URDF reader. Each input
// byte is one step of an XML text built here: an element opened (with attributes whose quoted
// values hold '<', '>' and '/'), closed, left self-closed, a comment, CDATA or a processing
// instruction holding tags, or text; the builder knows the real nesting depth. A text nested
// deeper than kMaxXmlDepth must be refused by ArmModel::loadUrdf before TinyXML parses it (a
// parse would recurse until the stack overflows, which the sanitizers report as a crash); any
// other text is read or refused with InputError, never anything else.

#include <algorithm>
#include <string>

#include "core/robot/arm_model.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handey;
  std::string text = "<robot name=\"fuzz\">\n";
  int depth = 1, deepest = 1;
  for (size_t k = 0; k < size; ++k) {
    const uint8_t b = data[k];
    switch (b % 8) {
      case 0:
      case 1:
      case 2:  // deeper, more often than anything else
        text += b & 0x80 ? "<link name=\"a>b/c<d\">" : "<g x='1>2' y=\"/>\">";
        deepest = std::max(deepest, ++depth);
        break;
      case 3:
        if (depth > 1) {
          text += b & 0x80 ? "</link>" : "</g>";
          --depth;
        }
        break;
      case 4:
        text += "<e a=\"<deep>\"/>";
        break;
      case 5:
        text += b & 0x80 ? "<!-- <x><y><z> -->" : "<![CDATA[<x><y>]]>";
        break;
      case 6:
        text += "<?pi <x> ?>";
        break;
      default:
        text += b & 0x80 ? "\n" : "text";
        break;
    }
  }
  while (depth-- > 1) text += "</g>";
  text += "<link name=\"base\"/></robot>\n";
  const std::string path = fuzz::writeTemp("deep.urdf", text);
  UrdfOptions options;
  options.load_meshes = false;
  bool refused_for_depth = false;
  try {
    ArmModel::loadUrdf(path, options);
  } catch (const InputError& e) {
    refused_for_depth = std::string(e.what()).find("nested more than") != std::string::npos;
  } catch (const std::exception& e) {
    fuzz::fail("ArmModel::loadUrdf", std::string("undocumented exception: ") + e.what());
  }
  if (deepest > kMaxXmlDepth && !refused_for_depth) {
    fuzz::fail("checkXmlDepth",
               "a text nested " + std::to_string(deepest) + " deep was not refused for its depth");
  }
  if (deepest <= kMaxXmlDepth && refused_for_depth) {
    fuzz::fail("checkXmlDepth",
               "a text nested only " + std::to_string(deepest) + " deep was refused for its depth");
  }
  return 0;
}
