"""Detection domain: detectors (ONNX YOLO, ONNX RetinaNet, OBIA thermal rule), dataset readers, evaluation."""
