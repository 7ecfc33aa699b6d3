import Foundation

/// Where `armocap serve` is and its pairing code: typed by hand (`192.168.1.20:7798`
/// and six digits) or scanned from the QR code serve prints and shows on its monitor
/// page, which holds a URI
/// `armocap://pair?addr=192.168.1.20:7798&addr=10.0.0.5:7798&code=123456`
/// (every LAN address of the computer, tried in order; `armocap.live.pairing` writes it).
public struct Pairing: Equatable, Sendable {
    public struct Address: Equatable, Sendable, CustomStringConvertible {
        public var host: String
        public var port: Int
        public init(host: String, port: Int) {
            self.host = host
            self.port = port
        }
        /// `host:port`, IPv6 hosts in brackets.
        public var description: String { host.contains(":") ? "[\(host)]:\(port)" : "\(host):\(port)" }
        /// The WebSocket URL of the server.
        public var url: String { "ws://\(description)/" }
    }

    public var addresses: [Address]
    public var code: String

    public init(addresses: [Address], code: String) {
        self.addresses = addresses
        self.code = code
    }

    /// A pairing from what a person typed: an address (`host`, `host:port`,
    /// `[v6]:port`; the port defaults to 7798) and a six-digit code.
    public static func typed(address: String, code: String) throws -> Pairing {
        Pairing(addresses: [try parseAddress(address)], code: try checkCode(code))
    }

    /// A pairing from a scanned `armocap://pair?...` URI.
    public static func scanned(_ uri: String) throws -> Pairing {
        guard let c = URLComponents(string: uri.trimmingCharacters(in: .whitespacesAndNewlines)),
              c.scheme == "armocap", c.host == "pair" else {
            throw PairingError("not an armocap pairing code (armocap://pair?...)")
        }
        let items = c.queryItems ?? []
        let addresses = try items.filter { $0.name == "addr" }.compactMap(\.value).map(parseAddress)
        guard !addresses.isEmpty else { throw PairingError("the pairing code names no address") }
        guard let code = items.first(where: { $0.name == "code" })?.value else {
            throw PairingError("the pairing code carries no code: type it from the computer's screen")
        }
        return Pairing(addresses: addresses, code: try checkCode(code))
    }

    /// `host[:port]` or `[v6][:port]`; the port defaults to 7798.
    public static func parseAddress(_ text: String) throws -> Address {
        var s = text.trimmingCharacters(in: .whitespacesAndNewlines)
        for prefix in ["ws://", "http://"] where s.lowercased().hasPrefix(prefix) { s = String(s.dropFirst(prefix.count)) }
        if s.hasSuffix("/") { s.removeLast() }
        var host = s, portText: Substring? = nil
        if s.hasPrefix("[") {
            guard let close = s.firstIndex(of: "]") else { throw PairingError("'\(text)': a [ without its ]") }
            host = String(s[s.index(after: s.startIndex)..<close])
            let rest = s[s.index(after: close)...]
            if rest.hasPrefix(":") { portText = rest.dropFirst() } else if !rest.isEmpty {
                throw PairingError("'\(text)': text after the address")
            }
        } else if let colon = s.lastIndex(of: ":"), s.firstIndex(of: ":") == colon {
            host = String(s[..<colon])
            portText = s[s.index(after: colon)...]
        }
        guard !host.isEmpty, !host.contains(where: { $0 == " " || $0 == "/" || $0 == "?" || $0 == "#" }) else {
            throw PairingError("'\(text)' is not an address (type what armocap serve printed, e.g. 192.168.1.20:7798)")
        }
        var port = LiveProtocol.defaultPort
        if let p = portText {
            guard let n = Int(p), (1...65535).contains(n) else { throw PairingError("'\(text)': the port must be 1 to 65535") }
            port = n
        }
        return Address(host: host, port: port)
    }

    static func checkCode(_ code: String) throws -> String {
        let c = code.trimmingCharacters(in: .whitespaces)
        guard c.count == 6, c.allSatisfy({ $0.isASCII && $0.isNumber }) else {
            throw PairingError("the pairing code is six digits, as armocap serve prints it")
        }
        return c
    }
}

public struct PairingError: Error, Equatable, CustomStringConvertible {
    public let description: String
    public init(_ description: String) { self.description = description }
}
