import ArmocapKit
import Foundation
import XCTest

final class TakeWriterTests: XCTestCase {
    func testHeaderAndFramesAreTheDocumentedJSONLines() throws {
        let path = temporaryPath("a.take.jsonl")
        let w = try TakeWriter(path: path, header: makeHeader())
        for k in 0..<3 { try w.append(makeFrame(k)) }
        try w.close()
        let ls = lines(of: path)
        XCTAssertEqual(ls.count, 5)  // header, 3 frames, and the empty text after the last newline
        XCTAssertEqual(ls.last, "")
        let h = object(ls[0])
        XCTAssertEqual(h["format"] as? String, "armocap.take")
        XCTAssertEqual(h["version"] as? Int, 2)
        XCTAssertEqual((h["source"] as? [String: String])?["model"], "iPhone \"test\"")
        let skeleton = h["skeleton"] as! [String: Any]
        XCTAssertEqual(skeleton["parents"] as? [Int], [-1, 0, 1, 2, 3])
        XCTAssertEqual((skeleton["neutral_local"] as? [[Double]])?[1][13], 0.1)
        let f = object(ls[2])
        XCTAssertEqual(f["t"] as! Double, 1.0 / 60, accuracy: 1e-9)  // since the first frame
        XCTAssertEqual(Float((f["model"] as! [[Double]])[2][13]), Float(0.31))  // float32 exactly
        XCTAssertEqual(Float((f["model"] as! [[Double]])[2][14]), Float(1.0 / 3.0))
        XCTAssertEqual(f["joint_tracked"] as? [Bool], [true, true, true, false, true])  // frame 1
        XCTAssertEqual((f["camera"] as? [Double])?.map { Float($0) }, Matrix4.translation(0, 1.4, 1.5).values)
        XCTAssertEqual((f["intrinsics"] as? [Double])?.count, 9)
        XCTAssertEqual(f["state"] as? String, "normal")
        XCTAssertNil(f["reason"])
        XCTAssertEqual(object(ls[1])["reason"] as? String, "excessiveMotion")
    }

    func testNonFiniteNumbersAreNull() throws {
        let path = temporaryPath("nan.take.jsonl")
        let w = try TakeWriter(path: path, header: makeHeader())
        var f = makeFrame(0)
        f.model[2].values[12] = .nan
        f.anchor.values[0] = .infinity
        try w.append(f)
        try w.close()
        let fr = object(lines(of: path)[1])
        XCTAssertTrue((fr["model"] as! [[Any]])[2][12] is NSNull)
        XCTAssertTrue((fr["anchor"] as! [Any])[0] is NSNull)
    }

    func testFlushesEveryIntervalAndOnSync() throws {
        let clock = ManualClock()
        let path = temporaryPath("flush.take.jsonl")
        let w = try TakeWriter(path: path, header: makeHeader(), flushInterval: 0.05, clock: clock.read)
        let afterHeader = lines(of: path).count
        XCTAssertEqual(afterHeader, 2)  // the header is written at once
        for k in 0..<200 {  // far longer than one interval's worth of frames
            clock.now = Double(k) / 60
            try w.append(makeFrame(k))
            let onDisk = lines(of: path).count - 2
            // at most the frames of the last interval are held back
            XCTAssertGreaterThanOrEqual(onDisk, k + 1 - 4, "frame \(k)")
        }
        clock.now += 0.01
        try w.flushIfDue()  // not due yet: the last frames still wait
        let waiting = 200 - (lines(of: path).count - 2)
        clock.now += 0.05
        try w.flushIfDue()
        XCTAssertEqual(lines(of: path).count - 2, 200)
        XCTAssertLessThanOrEqual(waiting, 3)
        try w.close()
        XCTAssertEqual(w.framesWritten, 200)
    }

    func testTimesThatDoNotIncreaseAreSkipped() throws {
        let path = temporaryPath("times.take.jsonl")
        let w = try TakeWriter(path: path, header: makeHeader())
        XCTAssertTrue(try w.append(makeFrame(1)))
        XCTAssertFalse(try w.append(makeFrame(1)))
        XCTAssertFalse(try w.append(makeFrame(0)))
        var f = makeFrame(2)
        f.timestamp = .nan
        XCTAssertFalse(try w.append(f))
        XCTAssertTrue(try w.append(makeFrame(2)))
        try w.close()
        XCTAssertEqual(w.skipped, 3)
        XCTAssertEqual(lines(of: path).count, 4)
    }

    func testNeverReplacesAFileAndRefusesBadInput() throws {
        let path = temporaryPath("exists.take.jsonl")
        XCTAssertTrue(FileManager.default.createFile(atPath: path, contents: Data("mine".utf8)))
        XCTAssertThrowsError(try TakeWriter(path: path, header: makeHeader()))
        XCTAssertEqual(try String(contentsOfFile: path, encoding: .utf8), "mine")
        var bad = makeHeader()
        bad.parents[3] = 4
        XCTAssertThrowsError(try TakeWriter(path: temporaryPath("b.take.jsonl"), header: bad)) { e in
            XCTAssertTrue("\(e)".contains("parents[3]"), "\(e)")
        }
        let w = try TakeWriter(path: temporaryPath("c.take.jsonl"), header: makeHeader())
        XCTAssertThrowsError(try w.append(makeFrame(0, joints: 4)))
    }

    func testFileNameCarriesDateAndTime() {
        let date = Date(timeIntervalSince1970: 1_797_235_815)  // 2026-12-14 07:30:15 UTC
        let name = TakeWriter.fileName(date: date, name: "Jo's take")
        XCTAssertTrue(name.hasSuffix("-Jo-s-take.take.jsonl"), name)
        XCTAssertEqual(name.count, "yyyyMMdd-HHmmss".count + "-Jo-s-take.take.jsonl".count)
    }

    func testJSONNumbersAndStrings() throws {
        // shortest text that reads back as the same Float, whole numbers without ".0"
        for x: Float in [0.1, 1.0 / 3.0, -2.5e-7, 123456.78, 1, -0, 3e38] {
            let line = TakeWriter.frameLine(TakeFrame(timestamp: 0, anchor: .translation(x, 0, 0), model: [],
                                                      jointTracked: []), t: 0)
            let anchor = object(line)["anchor"] as! [Double]
            XCTAssertEqual(Float(anchor[12]), x)
        }
        let h = TakeHeader(joints: ["a\"b\\c\n\u{1}é"], parents: [-1], neutralLocal: [.identity], fps: 30)
        let name = ((object(TakeWriter.headerLine(h))["skeleton"] as! [String: Any])["joints"] as! [String])[0]
        XCTAssertEqual(name, "a\"b\\c\n\u{1}é")
    }
}

final class TakeFileSummaryTests: XCTestCase {
    func testSummaryOfAWholeAndACutOffTake() throws {
        let path = temporaryPath("s.take.jsonl")
        let w = try TakeWriter(path: path, header: makeHeader())
        for k in 0..<121 { try w.append(makeFrame(k)) }
        try w.close()
        var s = try TakeFileSummary(path: path)
        XCTAssertEqual(s.frames, 121)
        XCTAssertEqual(s.duration, 2, accuracy: 1e-9)
        XCTAssertEqual(s.bytes, w.bytesWritten)
        // cut in the middle of the last line, as a dead battery leaves it
        let data = try Data(contentsOf: URL(fileURLWithPath: path))
        try data.prefix(data.count - 40).write(to: URL(fileURLWithPath: path))
        s = try TakeFileSummary(path: path)
        XCTAssertEqual(s.frames, 120)
        XCTAssertEqual(s.duration, 119.0 / 60, accuracy: 1e-9)
    }
}

final class NeutralModelTests: XCTestCase {
    func testNeutralModelWrittenOnlyWhenItAgreesByFK() throws {
        var h = makeHeader()
        h.neutralModel = h.modelFromLocal()
        XCTAssertEqual(h.neutralModel![3].translation.y, 0.3, accuracy: 1e-6)  // three bones of 0.1 m
        XCTAssertTrue(h.neutralModelAgrees())
        var skeleton = object(TakeWriter.headerLine(h))["skeleton"] as! [String: Any]
        XCTAssertEqual((skeleton["neutral_model"] as? [[Double]])?.count, 5)
        h.neutralModel![2].values[13] += 0.01  // a centimetre off: armocap would refuse the take
        XCTAssertFalse(h.neutralModelAgrees())
        skeleton = object(TakeWriter.headerLine(h))["skeleton"] as! [String: Any]
        XCTAssertNil(skeleton["neutral_model"])
    }
}
