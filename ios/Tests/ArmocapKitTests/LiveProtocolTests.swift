import ArmocapKit
import XCTest

final class LiveProtocolTests: XCTestCase {
    func testTrailerSizeIsTheDocumentedOne() {
        XCTAssertEqual(LiveProtocol.frameTrailerSize(joints: 91), 6080)
        XCTAssertEqual(LiveProtocol.frameTrailerSize(joints: 4), 4 * (41 + 64) + 4)
        XCTAssertEqual(LiveProtocol.frameTrailerSize(joints: 5), 4 * (41 + 80) + 8)
    }

    func testHelloAndFramesRoundTrip() throws {
        let header = makeHeader(joints: 7)
        let hello = LiveProtocol.hello(header, code: "123456", client: "tests")
        let (h, code) = try LiveProtocol.decodeHello(hello)
        XCTAssertEqual(code, "123456")
        XCTAssertEqual(h.joints, header.joints)
        XCTAssertEqual(h.parents, header.parents)
        XCTAssertEqual(h.neutralLocal, header.neutralLocal)
        XCTAssertEqual(h.source["app"], "tests")
        var enc = FrameEncoder(joints: 7)
        for k in 0..<50 {  // one buffer, reused: every frame must come back as itself
            let f = makeFrame(k, joints: 7)
            let m = try enc.encode(f, seq: 3 * k)
            XCTAssertEqual(m.count, 8 + Int(m[0]) + Int(m[1]) << 8 + LiveProtocol.frameTrailerSize(joints: 7))
            let (seq, g) = try LiveProtocol.decodeFrame(m, joints: 7)
            XCTAssertEqual(seq, 3 * k)
            // Foundation's JSON parser on Linux can miss the last bit of a Double
            // (Python's does not); everything else comes back exactly
            XCTAssertEqual(g.timestamp, f.timestamp, accuracy: 1e-9)
            var h = g
            h.timestamp = f.timestamp
            XCTAssertEqual(h, f)
        }
        XCTAssertThrowsError(try enc.encode(makeFrame(0, joints: 6), seq: 0))
    }

    func testUnknownCameraIsZerosAndComesBackNil() throws {
        var f = makeFrame(0)
        f.camera = nil
        f.intrinsics = nil
        var enc = FrameEncoder(joints: 5)
        let (_, g) = try LiveProtocol.decodeFrame(try enc.encode(f, seq: 0), joints: 5)
        XCTAssertNil(g.camera)
        XCTAssertNil(g.intrinsics)
    }

    func testDamagedMessagesAreErrors() {
        let good = Wire.pack(json: "{\"t\":\"welcome\"}", trailer: [1, 2, 3])
        XCTAssertEqual(try LiveProtocol.serverMessage(good), .welcome(server: ""))
        XCTAssertThrowsError(try Wire.unpack(Array(good.dropLast())))
        XCTAssertThrowsError(try Wire.unpack([1, 0, 0]))
        XCTAssertThrowsError(try Wire.unpack(Wire.pack(json: "[1]")))
        XCTAssertThrowsError(try Wire.unpack(Wire.pack(json: "{\"t\":")))
        XCTAssertEqual(try LiveProtocol.serverMessage(Wire.pack(json: "{\"t\":\"deny\",\"reason\":\"x\"}")), .deny(reason: "x"))
    }

    func testCommandsAndBye() throws {
        XCTAssertEqual(try Wire.unpack(LiveProtocol.command(.calibrate)).object["cmd"] as? String, "calibrate")
        XCTAssertEqual(try Wire.unpack(LiveProtocol.command(.zero)).object["t"] as? String, "cmd")
        XCTAssertEqual(try Wire.unpack(LiveProtocol.bye(reason: "a \"b\"")).object["reason"] as? String, "a \"b\"")
    }
}
