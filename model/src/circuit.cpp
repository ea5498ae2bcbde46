#include "bcg/model/circuit.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <set>
#include <span>
#include <sstream>

#include <toml++/toml.h>

#include "bcg/error.hpp"
#include "default_circuit_toml.hpp"
#include "elements/registry.hpp"

namespace bcg::model {
namespace {

std::string trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t");
  return std::string(s.substr(first, last - first + 1));
}

bool parse_number(const std::string& text, double& value) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  value = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && errno != ERANGE;
}

bool is_identifier(std::string_view s) {
  if (s.empty() || std::isdigit(static_cast<unsigned char>(s[0]))) return false;
  for (char ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '_') return false;
  return true;
}

std::string format_value(double v) {
  std::ostringstream out;
  out.precision(17);
  out << v;
  return out.str();
}

// Reads one netlist: every error names file:line and the key.
class Reader {
 public:
  Reader(std::string where) : where_(std::move(where)) {}

  std::string at(const toml::node& node) const {
    const auto& src = node.source();
    return src.begin ? where_ + ":" + std::to_string(src.begin.line) : where_;
  }
  std::string at(const toml::table& table, std::string_view key) const {
    const toml::node* node = table.get(key);
    return at(node ? *node : static_cast<const toml::node&>(table));
  }

  const toml::table& table(const toml::table& parent, std::string_view key) const {
    const toml::table* t = parent[key].as_table();
    if (!t) fail_data(at(parent, key), parent.contains(key) ? "'" + std::string(key) + "' that is not a table"
                                                         : "no [" + std::string(key) + "] table",
                      "a [" + std::string(key) + "] table");
    return *t;
  }

  std::string text(const toml::table& t, std::string_view key, bool required = true) const {
    const toml::node* node = t.get(key);
    if (!node) {
      if (required) fail_data(at(t), "no '" + std::string(key) + "'", "a '" + std::string(key) + "' string");
      return {};
    }
    const auto* s = node->as_string();
    if (!s) fail_data(at(*node), "'" + std::string(key) + "' that is not a string", "a string");
    return s->get();
  }

  std::optional<double> number(const toml::table& t, std::string_view key) const {
    const toml::node* node = t.get(key);
    if (!node) return std::nullopt;
    const auto v = node->value<double>();
    if (!v || !std::isfinite(*v))
      fail_data(at(*node), "'" + std::string(key) + "' = " + toml_text(*node), "a finite number");
    return *v;
  }

  static std::string toml_text(const toml::node& node) {
    std::ostringstream out;
    node.visit([&](const auto& value) { out << value; });
    return out.str();
  }

  Expression expression(const toml::table& t, std::string_view key, const Parameters& parameters) const {
    const std::string value = text(t, key);
    Expression e;
    e.text = value;
    std::string_view rest = value;
    while (true) {
      const auto plus = rest.find('+');
      const std::string term = trim(rest.substr(0, plus));
      double number_value = 0;
      if (parse_number(term, number_value)) {
        e.constant += number_value;
      } else if (is_identifier(term) && parameters.find(term)) {
        e.names.push_back(term);
      } else {
        fail_data(at(t, key), "'" + std::string(key) + "' = \"" + value + "\" with term '" + term + "'",
                  is_identifier(term) ? "a parameter defined in [parameters]"
                                      : "a sum of parameter names and numbers, such as \"RL + R1 + R2a\"");
      }
      if (plus == std::string_view::npos) break;
      rest = rest.substr(plus + 1);
    }
    return e;
  }

  void only_keys(const toml::table& t, const std::vector<std::string_view>& allowed) const {
    for (const auto& [key, node] : t) {
      bool ok = false;
      for (auto a : allowed) ok = ok || key.str() == a;
      if (!ok) {
        std::string list;
        for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        fail_data(at(node), "unknown key '" + std::string(key.str()) + "'", "one of " + list);
      }
    }
  }

  std::string where_;
};

// The table of an element, for the keys its kind reads itself.
class TableOfElement final : public detail::ElementTable {
 public:
  TableOfElement(const Reader& r, const toml::table& t) : r_(r), t_(t) {}
  bool contains(std::string_view key) const override { return t_.contains(key); }
  std::optional<double> number(std::string_view key) const override { return r_.number(t_, key); }
  [[noreturn]] void fail(std::string_view key, std::string found, std::string expected) const override {
    fail_data(r_.at(t_, key), std::move(found), std::move(expected));
  }

 private:
  const Reader& r_;
  const toml::table& t_;
};

// The kind named by t's 'kind', from the registry's table of kinds.
template <class Element>
const Element& element_kind(const Reader& r, const toml::table& t, std::span<const Element* const> kinds) {
  const std::string kind = r.text(t, "kind");
  std::string names;
  for (std::size_t i = 0; i < kinds.size(); ++i) {
    if (kinds[i]->kind() == kind) return *kinds[i];
    names += (i == 0 ? "" : i + 1 == kinds.size() ? " or " : ", ") + ("\"" + std::string(kinds[i]->kind()) + "\"");
  }
  fail_data(r.at(t, "kind"), "kind = \"" + kind + "\"", names);
}

// The keys an element's table may have: the common ones, then its kind's.
template <class Element>
std::vector<std::string_view> element_keys(const Element& kind, std::vector<std::string_view> first,
                                           const std::vector<std::string_view>& last) {
  std::vector<std::string_view> keys = std::move(first);
  for (const auto& value : kind.values()) keys.push_back(value.key);
  for (auto key : kind.other_keys()) keys.push_back(key);
  keys.insert(keys.end(), last.begin(), last.end());
  return keys;
}

// A node's keys after its kind's: its BCG coordinate and its initial state.
std::vector<std::string_view> node_state_keys(const detail::NodeElement& kind) {
  if (kind.takes_initial_pressure()) return {"y_cm", "initial_pressure_mmHg", "initial_volume_ml"};
  return {"y_cm", "initial_volume_ml"};
}

template <class Element>
std::vector<ElementValue> element_values(const Reader& r, const toml::table& t, const Element& kind,
                                         const Parameters& parameters) {
  std::vector<ElementValue> values;
  for (const auto& value : kind.values())
    values.push_back({std::string(value.key), r.expression(t, value.key, parameters)});
  return values;
}

const toml::array& array_of_tables(const Reader& r, const toml::table& root, std::string_view key) {
  const toml::array* a = root[key].as_array();
  if (!a || a->empty() || !a->is_array_of_tables())
    fail_data(r.at(root, key), "no [[" + std::string(key) + "]] entries", "at least one [[" + std::string(key) + "]] table");
  return *a;
}

}  // namespace

const Parameter* Parameters::find(std::string_view name) const {
  for (const auto& p : items)
    if (p.name == name) return &p;
  return nullptr;
}

double Parameters::get(std::string_view name) const {
  const Parameter* p = find(name);
  if (!p) fail_data("parameter " + std::string(name), "an unknown name", "a parameter of the circuit (see `bcg parameters`)");
  return p->value;
}

void Parameters::set(std::string_view name, double value) {
  for (auto& p : items) {
    if (p.name != name) continue;
    if (!std::isfinite(value))
      fail_data("parameter " + std::string(name), format_value(value), "a finite number");
    p.value = value;
    return;
  }
  fail_data("parameter " + std::string(name), "an unknown name", "a parameter of the circuit (see `bcg parameters`)");
}

void Parameters::set_from_text(std::string_view assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string_view::npos)
    fail_data("--set " + std::string(assignment), "no '='", "NAME=VALUE, such as qL=4.712");
  const std::string name = trim(assignment.substr(0, eq));
  const std::string text = trim(assignment.substr(eq + 1));
  double value = 0;
  if (!find(name)) get(name);  // the unknown-name error
  if (!parse_number(text, value))
    fail_data("parameter " + name, "'" + text + "'", "a number");
  set(name, value);
}

double Expression::evaluate(const Parameters& parameters) const {
  double sum = constant;
  for (const auto& name : names) sum += parameters.get(name);
  return sum;
}

std::size_t Circuit::node_index(std::string_view name) const {
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].name == name) return i;
  return static_cast<std::size_t>(-1);
}

void Circuit::validate(const Parameters& p) const {
  for (const auto& item : p.items)
    if (!std::isfinite(item.value))
      fail_data("parameter " + item.name, format_value(item.value), "a finite number");
  auto require = [&](const Expression& e, std::string_view what, bool allow_zero, const std::string& element) {
    for (const auto& name : e.names) {
      const double v = p.get(name);
      if (v < 0 || (!allow_zero && v == 0))
        fail_data("parameter " + name + " (" + element + ")", name + " = " + format_value(v),
                  std::string(allow_zero ? "a non-negative " : "a positive ") + std::string(what));
    }
    const double total = e.evaluate(p);
    if (total < 0 || (!allow_zero && total == 0))
      fail_data(element, "\"" + e.text + "\" = " + format_value(total),
                std::string(allow_zero ? "a non-negative " : "a positive ") + std::string(what));
  };
  require(period, "cycle length Tc (s)", false, "activation period");
  require(systole, "systole length (s)", false, "activation systole");
  require(blood_density, "blood density (g/ml)", false, "bcg blood_density");
  const double tc = period.evaluate(p), ts = systole.evaluate(p);
  const double ta = rise.evaluate(p), tb = fall.evaluate(p);
  if (ts >= tc)
    fail_data("parameter " + systole.text, "Ts = " + format_value(ts) + " s >= Tc = " + format_value(tc) + " s",
              "a systole shorter than the cycle (Ts < Tc)");
  if (ta >= tb)
    fail_data("parameter " + rise.text, "Ta = " + format_value(ta) + " s >= Tb = " + format_value(tb) + " s",
              "Ta < Tb");
  auto require_values = [&](const auto* kind, const std::vector<ElementValue>& values, const std::string& element,
                            const std::string& kind_name) {
    if (!kind || kind->values().size() != values.size())
      fail_data(element, "kind = \"" + kind_name + "\" with " + std::to_string(values.size()) + " values",
                "a kind of the netlist format with one value per key of it");
    for (std::size_t i = 0; i < values.size(); ++i) {
      const detail::ValueKey& key = kind->values()[i];
      require(values[i].expression, key.what, key.allow_zero, element);
    }
  };
  for (const auto& n : nodes) require_values(detail::find_node_element(n.kind), n.values, "node " + n.name, n.kind);
  for (const auto& b : branches)
    require_values(detail::find_branch_element(b.kind), b.values, "branch " + b.name, b.kind);
}

Circuit parse_circuit(std::string_view toml_text, const std::string& where) {
  toml::table root;
  try {
    root = toml::parse(toml_text, where);
  } catch (const toml::parse_error& e) {
    fail_data(where + ":" + std::to_string(e.source().begin.line), std::string(e.description()),
              "a valid TOML netlist");
  }
  const Reader r(where);
  r.only_keys(root, {"circuit", "activation", "bcg", "roles", "parameters", "nodes", "branches"});
  Circuit c;
  c.source_text = std::string(toml_text);
  if (const auto* info = root["circuit"].as_table()) {
    c.name = r.text(*info, "name", false);
    c.description = r.text(*info, "description", false);
  }

  const auto& params = r.table(root, "parameters");
  for (const auto& [key, node] : params) {
    const auto* t = node.as_table();
    if (!t) fail_data(r.at(node), "parameter '" + std::string(key.str()) + "' that is not a table",
                      "NAME = { value = ..., unit = \"...\", meaning = \"...\" }");
    if (!is_identifier(key.str()))
      fail_data(r.at(node), "parameter name '" + std::string(key.str()) + "'", "letters, digits and _");
    r.only_keys(*t, {"value", "unit", "meaning", "range"});
    const auto value = r.number(*t, "value");
    if (!value) fail_data(r.at(*t), "parameter " + std::string(key.str()) + " without 'value'", "a number");
    Parameter p{std::string(key.str()), *value, r.text(*t, "unit", false), r.text(*t, "meaning", false)};
    if (const auto* range_node = t->get("range")) {
      const auto* range = range_node->as_array();
      const auto bound = [&](std::size_t i) -> std::optional<double> {
        if (!range || range->size() != 2) return std::nullopt;
        if (const auto v = (*range)[i].value<double>()) return *v;
        return std::nullopt;
      };
      const auto low = bound(0), high = bound(1);
      if (!low || !high || !std::isfinite(*low) || !std::isfinite(*high) || !(*low < *high) ||
          !(*low <= p.value && p.value <= *high))
        fail_data(r.at(*range_node), "range of " + p.name + " that is not [low, high] around its value",
                  "range = [LOW, HIGH] with LOW <= value <= HIGH");
      p.range_low = *low;
      p.range_high = *high;
    }
    c.parameters.items.push_back(std::move(p));
  }

  std::set<std::string> names;  // nodes and branches share one namespace (CSV columns)
  auto element_name = [&](const toml::table& t) {
    std::string name = r.text(t, "name");
    if (!is_identifier(name)) fail_data(r.at(t, "name"), "name '" + name + "'", "letters, digits and _");
    if (!names.insert(name).second) fail_data(r.at(t, "name"), "a second element '" + name + "'", "unique names");
    return name;
  };
  for (const auto& entry : array_of_tables(r, root, "nodes")) {
    const auto& t = *entry.as_table();
    Node n;
    n.name = element_name(t);
    const detail::NodeElement& kind = element_kind(r, t, detail::node_elements());
    n.kind = kind.kind();
    r.only_keys(t, element_keys(kind, {"name", "kind"}, node_state_keys(kind)));
    n.values = element_values(r, t, kind, c.parameters);
    kind.read_others(TableOfElement(r, t), n);
    if (auto y = r.number(t, "y_cm")) { n.in_bcg = true; n.y_cm = *y; }
    const auto volume = r.number(t, "initial_volume_ml");
    const auto pressure = r.number(t, "initial_pressure_mmHg");
    if (volume && pressure)
      fail_data(r.at(t), "node " + n.name + " with both initial_volume_ml and initial_pressure_mmHg", "one of them");
    if (!volume && !pressure)
      fail_data(r.at(t), "node " + n.name + " without an initial state",
                kind.takes_initial_pressure() ? "initial_pressure_mmHg (or initial_volume_ml)" : "initial_volume_ml");
    n.initial_is_volume = volume.has_value();
    n.initial_value = volume ? *volume : *pressure;
    c.nodes.push_back(std::move(n));
  }

  auto node_ref = [&](const toml::table& t, std::string_view key) {
    const std::string name = r.text(t, key);
    const std::size_t i = c.node_index(name);
    if (i == static_cast<std::size_t>(-1))
      fail_data(r.at(t, key), std::string(key) + " = \"" + name + "\"", "the name of a node listed in [[nodes]]");
    return i;
  };
  std::size_t valve_count = 0;
  for (const auto& entry : array_of_tables(r, root, "branches")) {
    const auto& t = *entry.as_table();
    Branch b;
    b.name = element_name(t);
    const detail::BranchElement& kind = element_kind(r, t, detail::branch_elements());
    b.kind = kind.kind();
    r.only_keys(t, element_keys(kind, {"name", "kind", "from", "to"}, {}));
    b.from = node_ref(t, "from");
    b.to = node_ref(t, "to");
    if (b.from == b.to) fail_data(r.at(t, "to"), "a branch from a node to itself", "two different nodes");
    b.values = element_values(r, t, kind, c.parameters);
    kind.read_others(TableOfElement(r, t), b);
    if (kind.is_valve() && ++valve_count > 32)
      fail_data(r.at(t), "more than 32 valves", "at most 32");
    c.branches.push_back(std::move(b));
  }

  const auto& activation = r.table(root, "activation");
  r.only_keys(activation, {"period", "systole", "rise", "fall"});
  c.period = r.expression(activation, "period", c.parameters);
  c.systole = r.expression(activation, "systole", c.parameters);
  c.rise = r.expression(activation, "rise", c.parameters);
  c.fall = r.expression(activation, "fall", c.parameters);
  const auto& bcg = r.table(root, "bcg");
  r.only_keys(bcg, {"blood_density"});
  c.blood_density = r.expression(bcg, "blood_density", c.parameters);
  const auto& roles = r.table(root, "roles");
  r.only_keys(roles, {"left_ventricle", "right_ventricle", "aorta", "pulmonary_artery"});
  c.left_ventricle = node_ref(roles, "left_ventricle");
  c.right_ventricle = node_ref(roles, "right_ventricle");
  c.aorta = node_ref(roles, "aorta");
  if (roles.contains("pulmonary_artery")) c.pulmonary_artery = node_ref(roles, "pulmonary_artery");
  for (std::size_t v : {c.left_ventricle, c.right_ventricle})
    if (c.nodes[v].kind != "chamber")
      fail_data(r.at(roles), "ventricle role on node " + c.nodes[v].name + " that is not a chamber", "a chamber node");
  c.validate(c.parameters);
  return c;
}

Circuit load_circuit(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail_data(path.string(), "a file that cannot be read", "a netlist TOML file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_circuit(text.str(), path.string());
}

std::string_view default_circuit_text() { return detail::default_circuit_toml; }

const Circuit& default_circuit() {
  static const Circuit circuit = parse_circuit(default_circuit_text(), "default.toml");
  return circuit;
}

void apply_preset(Parameters& parameters, std::string_view spec) {
  const auto colon = spec.find(':');
  const std::string kind = trim(spec.substr(0, colon));
  double percent = 0;
  if (colon == std::string_view::npos || !parse_number(trim(spec.substr(colon + 1)), percent) ||
      !std::isfinite(percent))
    fail_data("--preset " + std::string(spec), "no percentage", "hfref:PCT or hfpef:PCT, such as hfref:25");
  if (kind == "hfref") {
    // HFrEF: reduced contractility, qL lowered by PCT % (section IV-C).
    if (percent < 0 || percent >= 100)
      fail_data("--preset " + std::string(spec), format_value(percent) + " %", "0 <= PCT < 100 for hfref");
    parameters.set("qL", parameters.get("qL") * (1.0 - percent / 100.0));
  } else if (kind == "hfpef") {
    // HFpEF: stiffer left ventricle, ELD raised by PCT %.
    if (percent < 0) fail_data("--preset " + std::string(spec), format_value(percent) + " %", "PCT >= 0 for hfpef");
    parameters.set("ELD", parameters.get("ELD") * (1.0 + percent / 100.0));
  } else {
    fail_data("--preset " + std::string(spec), "'" + kind + "'", "hfref or hfpef");
  }
}

}  // namespace bcg::model
