// The app's state: recording, streaming and what the screen shows. Capture work runs
// on BodyCapture's serial queue; @Published values are set on the main queue, ~10
// times a second.
#if canImport(ARKit) && canImport(SwiftUI) && canImport(RealityKit)
import ARKit
import ArmocapKit
import Combine
import RealityKit
import SwiftUI

final class RecorderModel: ObservableObject {
    // the screen
    @Published var recording = false
    @Published var recordingFile = ""
    @Published var fps = 0.0
    @Published var tracked = false
    @Published var trackingText = "starting..."
    @Published var thermal = ProcessInfo.processInfo.thermalState
    @Published var freeSpace = ""
    @Published var joints: [CGPoint?] = []
    @Published var jointTracked: [Bool] = []
    @Published var streamText = "not streaming"
    @Published var streamSent = 0
    @Published var streamDropped = 0
    @Published var error: String?
    @Published var takes: [URL] = []

    /// RealityKit's view owns the AR session; BodyCapture is that session's delegate.
    let arView = ARView(frame: .zero, cameraMode: .ar, automaticallyConfigureSession: false)
    private(set) var capture: BodyCapture!
    private let header: TakeHeader?
    private var writer: TakeWriter?
    private var sender: LiveSender?
    private var transport: WebSocketTransport?
    private var meter = RateMeter(window: 1)
    private var timer: DispatchSourceTimer?
    private var lastUI = 0.0
    private var lastFrame = 0.0
    private var observers: [NSObjectProtocol] = []

    static let takesFolder: URL = {
        let docs = FileManager.default.urls(for: .documentDirectory, in: .userDomainMask)[0]
        let folder = docs.appendingPathComponent("Takes", isDirectory: true)
        try? FileManager.default.createDirectory(at: folder, withIntermediateDirectories: true)
        return folder
    }()

    init() {
        header = BodyCapture.header()
        arView.renderOptions.insert(.disableMotionBlur)
        capture = BodyCapture(session: arView.session)
        capture.onFrame = { [weak self] f in self?.frame(f) }
        capture.onOverlay = { [weak self] points, tracked in
            DispatchQueue.main.async { self?.joints = points; self?.jointTracked = tracked }
        }
        capture.onError = { [weak self] e in DispatchQueue.main.async { self?.error = e } }
        // flush the recording and drive the link's clock even when no frame comes
        let t = DispatchSource.makeTimerSource(queue: capture.queue)
        t.schedule(deadline: .now(), repeating: .milliseconds(50))
        t.setEventHandler { [weak self] in
            guard let self else { return }
            try? self.writer?.flushIfDue()
            let t = now()
            self.sender?.tick(now: t)
            if t - self.lastFrame > 0.5 {  // no ARFrame with a body: tracking is lost
                DispatchQueue.main.async { self.tracked = false; self.trackingText = "no body in view"; self.fps = 0 }
            }
        }
        t.resume()
        timer = t
        let center = NotificationCenter.default
        observers.append(center.addObserver(forName: UIApplication.didEnterBackgroundNotification, object: nil,
                                            queue: nil) { [weak self] _ in
            // a call, the home button: everything written reaches the disk now
            self?.capture.queue.sync { try? self?.writer?.sync() }
        })
        observers.append(center.addObserver(forName: ProcessInfo.thermalStateDidChangeNotification, object: nil,
                                            queue: .main) { [weak self] _ in
            self?.thermal = ProcessInfo.processInfo.thermalState
        })
        refreshTakes()
    }

    deinit { observers.forEach { NotificationCenter.default.removeObserver($0) } }

    var supported: Bool { BodyCapture.isSupported && header != nil }

    func start() {
        guard supported else {
            error = "Body tracking needs an iPhone or iPad with an A12 chip or later."
            return
        }
        UIApplication.shared.isIdleTimerDisabled = true
        capture.start()
    }

    func pause() {
        stopRecording()
        capture.pause()
        UIApplication.shared.isIdleTimerDisabled = false
    }

    // -- recording ------------------------------------------------------------------

    func toggleRecording() { recording ? stopRecording() : startRecording() }

    func startRecording() {
        guard let header else { return }
        let url = RecorderModel.takesFolder.appendingPathComponent(TakeWriter.fileName(date: Date()))
        capture.queue.async {
            do {
                self.writer = try TakeWriter(path: url.path, header: header)
                DispatchQueue.main.async { self.recording = true; self.recordingFile = url.lastPathComponent }
            } catch {
                DispatchQueue.main.async { self.error = "\(error)" }
            }
        }
    }

    func stopRecording() {
        capture.queue.async {
            guard let w = self.writer else { return }
            self.writer = nil
            do { try w.close() } catch { DispatchQueue.main.async { self.error = "\(error)" } }
            DispatchQueue.main.async { self.recording = false; self.refreshTakes() }
        }
    }

    func refreshTakes() {
        let files = (try? FileManager.default.contentsOfDirectory(at: RecorderModel.takesFolder,
                                                                  includingPropertiesForKeys: [.contentModificationDateKey]))
            ?? []
        takes = files.filter { $0.lastPathComponent.hasSuffix(".take.jsonl") }
            .sorted { $0.lastPathComponent > $1.lastPathComponent }
        let values = try? RecorderModel.takesFolder.resourceValues(forKeys: [.volumeAvailableCapacityForImportantUsageKey])
        if let bytes = values?.volumeAvailableCapacityForImportantUsage {
            freeSpace = ByteCountFormatter.string(fromByteCount: bytes, countStyle: .file)
        }
    }

    func delete(_ url: URL) {
        guard url.lastPathComponent != recordingFile || !recording else { return }
        try? FileManager.default.removeItem(at: url)
        refreshTakes()
    }

    // -- streaming ------------------------------------------------------------------

    /// Starts streaming to `pairing` (replacing any link), sending while recording.
    func connect(_ pairing: Pairing, maxRate: Double? = nil) {
        guard let header else { return }
        capture.queue.async {
            self.sender?.stop(now: now())
            let s = LiveSender(pairing: pairing, header: header, client: "armocap recorder", capacity: 30, maxRate: maxRate)
            let t = WebSocketTransport(sender: s, queue: self.capture.queue)
            s.transport = t
            self.sender = s
            self.transport = t
            s.start(now: now())
        }
    }

    func disconnect() {
        capture.queue.async {
            self.sender?.stop(now: now())
            self.sender = nil
            self.transport = nil
            DispatchQueue.main.async { self.streamText = "not streaming" }
        }
    }

    func send(_ command: LiveProtocol.Command) {
        capture.queue.async { self.sender?.send(command) }
    }

    // -- every frame (on the capture queue) -------------------------------------------

    private func frame(_ f: TakeFrame) {
        let t = now()
        lastFrame = t
        meter.record(t)
        if let w = writer {
            do { try w.append(f) } catch {
                writer = nil
                DispatchQueue.main.async { self.error = "recording stopped: \(error)"; self.recording = false }
            }
        }
        sender?.offer(f, now: t)
        guard t - lastUI >= 0.1 else { return }
        lastUI = t
        let rate = meter.rate(now: t)
        let state = f.state.map { $0 == .limited ? "limited: \(f.reason)" : $0.rawValue } ?? "-"
        let link = sender.map { s -> String in
            switch s.link.state {
            case .streaming: return "streaming"
            case .refused(let r): return "refused: \(r)"
            case .waitingToRetry: return s.log.last ?? "reconnecting"
            default: return "connecting..."
            }
        } ?? "not streaming"
        let sent = sender?.sent ?? 0, dropped = sender?.dropped ?? 0, tracked = f.tracked
        DispatchQueue.main.async {
            self.fps = rate
            self.tracked = tracked
            self.trackingText = state
            self.streamText = link
            self.streamSent = sent
            self.streamDropped = dropped
        }
    }
}
#endif
