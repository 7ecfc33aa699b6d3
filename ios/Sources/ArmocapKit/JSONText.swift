/// Writing JSON by hand on the per-frame path: a frame is ~1,500 numbers, and
/// `JSONSerialization` would box each one. Numbers are written as the shortest text
/// that reads back as the same `Float` (Swift's `description`), so nothing is lost in
/// float32; non-finite numbers become `null`, which armocap reads as lost tracking.
struct JSONText {
    private(set) var text = ""

    init(capacity: Int = 0) { text.reserveCapacity(capacity) }

    mutating func raw(_ s: String) { text += s }

    mutating func number(_ x: Float) {
        if x.isFinite {
            text += x == x.rounded() && abs(x) < 1e7 ? String(Int(x)) : x.description
        } else {
            text += "null"
        }
    }

    mutating func number(_ x: Double) {
        text += x.isFinite ? x.description : "null"
    }

    mutating func numbers(_ xs: [Float]) {
        text += "["
        for (i, x) in xs.enumerated() {
            if i > 0 { text += "," }
            number(x)
        }
        text += "]"
    }

    mutating func matrices(_ ms: [Matrix4]) {
        text += "["
        for (i, m) in ms.enumerated() {
            if i > 0 { text += "," }
            numbers(m.values)
        }
        text += "]"
    }

    mutating func bools(_ bs: [Bool]) {
        text += "["
        for (i, b) in bs.enumerated() { text += i > 0 ? (b ? ",true" : ",false") : (b ? "true" : "false") }
        text += "]"
    }

    mutating func string(_ s: String) { text += JSONText.quoted(s) }

    /// `[1,2,3]`
    mutating func ints(_ xs: [Int]) {
        text += "[" + xs.map(String.init).joined(separator: ",") + "]"
    }

    /// `["a","b"]`
    mutating func strings(_ ss: [String]) {
        text += "[" + ss.map(JSONText.quoted).joined(separator: ",") + "]"
    }

    /// `{"k":"v",...}`, keys sorted (the same text for the same facts).
    mutating func stringObject(_ d: [String: String]) {
        text += "{" + d.keys.sorted().map { JSONText.quoted($0) + ":" + JSONText.quoted(d[$0]!) }.joined(separator: ",") + "}"
    }

    /// A frame's facts that the take line and the live frame both carry:
    /// `,"tracked":..,"scale":..` and, when known, `,"state":..,"reason":..`.
    mutating func frameFacts(_ f: TakeFrame) {
        text += f.tracked ? ",\"tracked\":true,\"scale\":" : ",\"tracked\":false,\"scale\":"
        number(f.scale)
        if let s = f.state {
            text += ",\"state\":"
            string(s.rawValue)
        }
        if !f.reason.isEmpty {
            text += ",\"reason\":"
            string(f.reason)
        }
    }

    /// `s` as a JSON string literal.
    static func quoted(_ s: String) -> String {
        var out = "\""
        for u in s.unicodeScalars {
            switch u {
            case "\"": out += "\\\""
            case "\\": out += "\\\\"
            case "\n": out += "\\n"
            case "\r": out += "\\r"
            case "\t": out += "\\t"
            case _ where u.value < 0x20:
                let hex = String(u.value, radix: 16)
                out += "\\u" + String(repeating: "0", count: 4 - hex.count) + hex
            default: out.unicodeScalars.append(u)
            }
        }
        return out + "\""
    }
}
