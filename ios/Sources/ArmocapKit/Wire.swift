import Foundation

/// The framing shared by armocap's live protocol v1 and tyrax-mocap's
/// (docs/live-protocol.md): one binary WebSocket message is
/// `[u32 jsonLen][u32 binLen][JSON][trailer]`, both lengths little-endian; the JSON is
/// one object whose `t` names the message; bulk numbers ride the trailer as
/// little-endian float32.
public enum Wire {
    /// The server closes a connection that sends a longer message.
    public static let maxMessageBytes = 64 * 1024

    /// One message from its JSON text and trailer.
    public static func pack(json: String, trailer: [UInt8] = []) -> [UInt8] {
        let body = Array(json.utf8)
        var out = [UInt8]()
        out.reserveCapacity(8 + body.count + trailer.count)
        appendU32(&out, UInt32(body.count))
        appendU32(&out, UInt32(trailer.count))
        out += body
        out += trailer
        return out
    }

    /// One message from a JSON object (for the rare messages; frames use `FrameEncoder`).
    public static func pack(object: [String: Any], trailer: [UInt8] = []) -> [UInt8] {
        let data = (try? JSONSerialization.data(withJSONObject: object, options: [.sortedKeys])) ?? Data("{}".utf8)
        return pack(json: String(decoding: data, as: UTF8.self), trailer: trailer)
    }

    /// A message's JSON object and trailer; throws `WireError` if the lengths do not add
    /// up or the JSON is not one object.
    public static func unpack(_ bytes: [UInt8]) throws -> (object: [String: Any], trailer: [UInt8]) {
        guard bytes.count >= 8 else { throw WireError("message of \(bytes.count) bytes, shorter than its 8-byte lengths") }
        let nJSON = Int(readU32(bytes, 0)), nBin = Int(readU32(bytes, 4))
        guard 8 + nJSON + nBin == bytes.count else {
            throw WireError("lengths \(nJSON) + \(nBin) do not add up to the message's \(bytes.count - 8) bytes")
        }
        let json = Data(bytes[8..<(8 + nJSON)])
        guard let object = (try? JSONSerialization.jsonObject(with: json)) as? [String: Any] else {
            throw WireError("the JSON part is not one JSON object")
        }
        return (object, Array(bytes[(8 + nJSON)...]))
    }

    static func appendU32(_ out: inout [UInt8], _ v: UInt32) {
        out.append(UInt8(v & 0xff)); out.append(UInt8((v >> 8) & 0xff))
        out.append(UInt8((v >> 16) & 0xff)); out.append(UInt8(v >> 24))
    }

    static func readU32(_ b: [UInt8], _ at: Int) -> UInt32 {
        UInt32(b[at]) | UInt32(b[at + 1]) << 8 | UInt32(b[at + 2]) << 16 | UInt32(b[at + 3]) << 24
    }

    static func appendFloats(_ out: inout [UInt8], _ xs: [Float]) {
        for x in xs { appendU32(&out, x.bitPattern) }
    }

    static func readFloats(_ b: [UInt8], _ at: Int, _ count: Int) -> [Float] {
        (0..<count).map { Float(bitPattern: readU32(b, at + 4 * $0)) }
    }
}

/// A message that does not follow the protocol.
public struct WireError: Error, Equatable, CustomStringConvertible {
    public let description: String
    public init(_ description: String) { self.description = description }
}
