#pragma once
// A strict little XML reader for the tests: it accepts a document only if it is
// well-formed (one root, tags nested and closed, attributes quoted and not
// repeated, only the five named entities and numeric ones, no stray '<' or '&')
// and gives back the elements with their attributes and text, in document order.

#include <cctype>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace caustic::test {

struct XmlElement {
    std::string name;
    std::map<std::string, std::string> attributes;
    std::string text;  // the character data directly inside, entities decoded
    int depth = 0;
};

class XmlReader {
  public:
    // Throws std::runtime_error with the offset for anything not well-formed.
    static std::vector<XmlElement> parse(const std::string& doc) {
        XmlReader r(doc);
        r.document();
        return r.elements_;
    }

  private:
    explicit XmlReader(const std::string& d) : d_(d) {}

    [[noreturn]] void fail(const std::string& why) const {
        throw std::runtime_error("XML not well-formed at offset " + std::to_string(k_) + ": " + why);
    }
    bool starts(const char* s) const { return d_.compare(k_, std::char_traits<char>::length(s), s) == 0; }
    void skipSpace() {
        while (k_ < d_.size() && std::isspace(static_cast<unsigned char>(d_[k_]))) ++k_;
    }
    std::string name() {
        const std::size_t b = k_;
        while (k_ < d_.size() && (std::isalnum(static_cast<unsigned char>(d_[k_])) || d_[k_] == '-' || d_[k_] == '_' ||
                                  d_[k_] == ':' || d_[k_] == '.'))
            ++k_;
        if (k_ == b || std::isdigit(static_cast<unsigned char>(d_[b]))) fail("expected a name");
        return d_.substr(b, k_ - b);
    }
    std::string decode(const std::string& raw) {
        std::string out;
        for (std::size_t i = 0; i < raw.size(); ++i) {
            if (raw[i] == '<') fail("'<' in text or an attribute");
            if (raw[i] != '&') {
                out += raw[i];
                continue;
            }
            const std::size_t semi = raw.find(';', i);
            if (semi == std::string::npos) fail("unterminated entity");
            const std::string e = raw.substr(i + 1, semi - i - 1);
            if (e == "amp")
                out += '&';
            else if (e == "lt")
                out += '<';
            else if (e == "gt")
                out += '>';
            else if (e == "quot")
                out += '"';
            else if (e == "apos")
                out += '\'';
            else if (e.size() > 1 && e[0] == '#') {
                const long v = e[1] == 'x' ? std::stol(e.substr(2), nullptr, 16) : std::stol(e.substr(1));
                if (v < 128)
                    out += static_cast<char>(v);
                else
                    out += '?';
            } else
                fail("unknown entity &" + e + ";");
            i = semi;
        }
        return out;
    }
    void document() {
        if (starts("<?xml")) {
            const std::size_t e = d_.find("?>", k_);
            if (e == std::string::npos) fail("unterminated declaration");
            k_ = e + 2;
        }
        skipSpace();
        if (k_ >= d_.size() || d_[k_] != '<') fail("no root element");
        element(0);
        skipSpace();
        if (k_ != d_.size()) fail("content after the root element");
    }
    void element(int depth) {
        ++k_;  // '<'
        XmlElement el;
        el.name = name();
        el.depth = depth;
        for (;;) {
            const std::size_t before = k_;
            skipSpace();
            if (k_ >= d_.size()) fail("unterminated tag");
            if (starts("/>")) {
                k_ += 2;
                elements_.push_back(el);
                return;
            }
            if (d_[k_] == '>') {
                ++k_;
                break;
            }
            if (k_ == before) fail("attributes must be separated by space");
            const std::string a = name();
            skipSpace();
            if (k_ >= d_.size() || d_[k_] != '=') fail("attribute " + a + " without '='");
            ++k_;
            skipSpace();
            if (k_ >= d_.size() || (d_[k_] != '"' && d_[k_] != '\'')) fail("attribute " + a + " not quoted");
            const char q = d_[k_++];
            const std::size_t e = d_.find(q, k_);
            if (e == std::string::npos) fail("unterminated attribute " + a);
            if (el.attributes.count(a)) fail("attribute " + a + " repeated");
            el.attributes[a] = decode(d_.substr(k_, e - k_));
            k_ = e + 1;
        }
        const std::size_t index = elements_.size();
        elements_.push_back(el);
        std::string text;
        for (;;) {
            if (k_ >= d_.size()) fail("element " + el.name + " not closed");
            if (starts("</")) {
                k_ += 2;
                const std::string closing = name();
                if (closing != el.name) fail("</" + closing + "> closes <" + el.name + ">");
                skipSpace();
                if (k_ >= d_.size() || d_[k_] != '>') fail("bad closing tag");
                ++k_;
                elements_[index].text = decode(text);
                return;
            }
            if (starts("<!--")) {
                const std::size_t e = d_.find("-->", k_);
                if (e == std::string::npos) fail("unterminated comment");
                k_ = e + 3;
                continue;
            }
            if (d_[k_] == '<') {
                element(depth + 1);
                continue;
            }
            text += d_[k_++];
        }
    }

    const std::string& d_;
    std::size_t k_ = 0;
    std::vector<XmlElement> elements_;
};

}  // namespace caustic::test
