#pragma once
/// @file urdf_xml.hpp
/// The XML parser that urdfdom itself brings (TinyXML in urdfdom 3, TinyXML-2 in urdfdom 4, whichever
/// <urdf_parser/urdf_parser.h> includes), read into a small tree of elements: what UrdfArm needs to check a URDF
/// before urdfdom sees it and to read SRDF. Part of the urdf component; it adds no dependency of its own.

#include <urdf_parser/urdf_parser.h>  // includes the XML parser's header, which defines one of the guards below

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#if !defined(TINYXML2_INCLUDED) && !defined(TINYXML_INCLUDED)
#error "urdf_parser.h brought neither TinyXML nor TinyXML-2: this urdfdom is not one nodtamp knows"
#endif

namespace nodtamp::robot::detail_xml {

/// One element: its name, attributes in document order, child elements (text and comments dropped) and line.
struct Element {
  std::string name;
  std::vector<std::pair<std::string, std::string>> attributes;
  std::vector<Element> children;
  int line = 0;

  /// The value of attribute `key`, or nullptr.
  const std::string* attribute(std::string_view key) const {
    for (const auto& [k, v] : attributes)
      if (k == key) return &v;
    return nullptr;
  }
  /// The first child element named `child`, or nullptr.
  const Element* child(std::string_view child_name) const {
    for (const auto& c : children)
      if (c.name == child_name) return &c;
    return nullptr;
  }
};

/// The root element, or the parser's reason in `error` (root empty then).
struct Document {
  Element root;
  std::string error;
};

/// Elements deeper than this below the root are not kept: URDF's and SRDF's structure needs three levels.
inline constexpr int kKeptDepth = 4;

#if defined(TINYXML2_INCLUDED)
inline Element convert(const tinyxml2::XMLElement& e, int depth) {
  Element out;
  out.name = e.Name() ? e.Name() : "";
  out.line = e.GetLineNum();
  for (const tinyxml2::XMLAttribute* a = e.FirstAttribute(); a; a = a->Next())
    out.attributes.emplace_back(a->Name(), a->Value());
  if (depth < kKeptDepth)
    for (const tinyxml2::XMLElement* c = e.FirstChildElement(); c; c = c->NextSiblingElement())
      out.children.push_back(convert(*c, depth + 1));
  return out;
}
inline Document parse(const std::string& text) {
  tinyxml2::XMLDocument doc;
  Document out;
  if (doc.Parse(text.c_str(), text.size()) != tinyxml2::XML_SUCCESS) {
    out.error = doc.ErrorStr() ? doc.ErrorStr() : "not well-formed XML";
    return out;
  }
  const tinyxml2::XMLElement* root = doc.RootElement();
  if (!root) out.error = "no root element";
  else out.root = convert(*root, 0);
  return out;
}
#else
inline Element convert(const TiXmlElement& e, int depth) {
  Element out;
  out.name = e.Value() ? e.Value() : "";
  out.line = e.Row();
  for (const TiXmlAttribute* a = e.FirstAttribute(); a; a = a->Next()) out.attributes.emplace_back(a->Name(), a->Value());
  if (depth < kKeptDepth)
    for (const TiXmlElement* c = e.FirstChildElement(); c; c = c->NextSiblingElement())
      out.children.push_back(convert(*c, depth + 1));
  return out;
}
inline Document parse(const std::string& text) {
  TiXmlDocument doc;
  doc.Parse(text.c_str());
  Document out;
  if (doc.Error()) {
    out.error = std::string(doc.ErrorDesc() ? doc.ErrorDesc() : "not well-formed XML") + " at line " +
                std::to_string(doc.ErrorRow());
    return out;
  }
  const TiXmlElement* root = doc.RootElement();
  if (!root) out.error = "no root element";
  else out.root = convert(*root, 0);
  return out;
}
#endif

}  // namespace nodtamp::robot::detail_xml
