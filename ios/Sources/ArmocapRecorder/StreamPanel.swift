#if canImport(SwiftUI) && canImport(ARKit)
import ArmocapKit
import SwiftUI
#if canImport(VisionKit)
import VisionKit
#endif

/// The live link: the server's address and pairing code (typed or scanned from the QR
/// code `armocap serve` prints), connect, and the calibrate/zero commands with a countdown.
struct StreamPanel: View {
    @EnvironmentObject var model: RecorderModel
    @Environment(\.dismiss) private var dismiss
    @AppStorage("serverAddress") private var address = ""
    @AppStorage("pairingCode") private var code = ""
    @AppStorage("maxRate") private var maxRate = 60.0
    @State private var scanned: Pairing?
    @State private var scanning = false
    @State private var problem: String?
    @State private var countdown: Int?
    @State private var pending: LiveProtocol.Command?

    var body: some View {
        NavigationStack {
            Form {
                Section("armocap serve") {
                    TextField("address, e.g. 192.168.1.20:7798", text: $address)
                        .keyboardType(.numbersAndPunctuation).textInputAutocapitalization(.never).autocorrectionDisabled()
                    TextField("pairing code (6 digits)", text: $code).keyboardType(.numberPad)
                    #if canImport(VisionKit)
                    Button("Scan the QR code") { scanning = true }
                        .disabled(!(DataScannerViewController.isSupported && DataScannerViewController.isAvailable))
                    #endif
                    Stepper("send at most \(Int(maxRate)) frames/s", value: $maxRate, in: 10...60, step: 10)
                    if let problem { Text(problem).foregroundStyle(.red).font(.footnote) }
                }
                Section {
                    Button("Connect") { connect() }
                    Button("Disconnect", role: .destructive) { model.disconnect() }
                    Text("\(model.streamText) · sent \(model.streamSent) · dropped \(model.streamDropped)")
                        .font(.footnote.monospacedDigit()).foregroundStyle(.secondary)
                }
                Section("the performer") {
                    Button("Calibrate (T-pose) in 5 s") { start(.calibrate) }
                    Button("Zero position and heading in 5 s") { start(.zero) }
                    if let countdown { Text("\(countdown)").font(.system(size: 64, weight: .bold)).frame(maxWidth: .infinity) }
                }
            }
            .navigationTitle("Live link")
            .toolbar { ToolbarItem(placement: .confirmationAction) { Button("Done") { dismiss() } } }
            #if canImport(VisionKit)
            .sheet(isPresented: $scanning) {
                QRScanner { text in
                    scanning = false
                    do {
                        let p = try Pairing.scanned(text)
                        address = p.addresses.first?.description ?? ""
                        code = p.code
                        scanned = p
                        problem = nil
                    } catch {
                        problem = "\(error)"
                    }
                }
                .onAppear { model.pause() }  // one camera: ARKit gives it up while scanning
                .onDisappear { model.start() }
                .ignoresSafeArea()
            }
            #endif
        }
    }

    private func connect() {
        do {
            var p = try Pairing.typed(address: address, code: code)
            if let s = scanned, s.code == p.code, s.addresses.first == p.addresses.first { p = s }  // every address scanned
            problem = nil
            model.connect(p, maxRate: maxRate >= 60 ? nil : maxRate)
        } catch {
            problem = "\(error)"
        }
    }

    private func start(_ command: LiveProtocol.Command) {
        guard countdown == nil else { return }
        pending = command
        countdown = 5
        Timer.scheduledTimer(withTimeInterval: 1, repeats: true) { timer in
            guard let c = countdown else { return timer.invalidate() }
            if c <= 1 {
                timer.invalidate()
                countdown = nil
                if let p = pending { model.send(p) }
                pending = nil
            } else {
                countdown = c - 1
            }
        }
    }
}

#if canImport(VisionKit)
/// VisionKit's data scanner, QR codes only; calls `found` with the first payload.
struct QRScanner: UIViewControllerRepresentable {
    let found: (String) -> Void

    func makeUIViewController(context: Context) -> DataScannerViewController {
        let scanner = DataScannerViewController(recognizedDataTypes: [.barcode(symbologies: [.qr])],
                                                qualityLevel: .balanced, recognizesMultipleItems: false,
                                                isHighFrameRateTrackingEnabled: false, isHighlightingEnabled: true)
        scanner.delegate = context.coordinator
        try? scanner.startScanning()
        return scanner
    }

    func updateUIViewController(_ scanner: DataScannerViewController, context: Context) {}

    func makeCoordinator() -> Coordinator { Coordinator(found: found) }

    final class Coordinator: NSObject, DataScannerViewControllerDelegate {
        let found: (String) -> Void
        private var done = false
        init(found: @escaping (String) -> Void) { self.found = found }

        func dataScanner(_ scanner: DataScannerViewController, didAdd items: [RecognizedItem], allItems: [RecognizedItem]) {
            guard !done else { return }
            for case .barcode(let code) in items {
                if let text = code.payloadStringValue {
                    done = true
                    scanner.stopScanning()
                    found(text)
                    return
                }
            }
        }
    }
}
#endif
#endif
